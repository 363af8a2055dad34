//! Interruption by signals (issues 37 and 38): two signals at the same
//! instant (Ctrl-C twice, or SIGINT and SIGTERM together) still checkpoint
//! every group before the exit and say so as an interruption (not as an
//! error); a third signal, during a checkpoint that never ends, exits at
//! once and says the checkpoint is lost. Either way the resumed run writes
//! the files of an uninterrupted one.

use crate::common::{assert_same_files, imsim, scratch, send_signal};

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn issue_37_two_signals_at_once_still_checkpoint_every_group() {
    let dir = scratch("issue-37-two-signals");
    let reference = dir.join("reference");
    let run = |out: &Path| {
        imsim(
            "run --condition tp --replications 4 --group-size 1 --threads 2 --trials 100000 --force"
                .split(' '),
        )
        .args(["--out", out.to_str().unwrap()])
    };
    run(&reference).ok();
    for (case, signals) in [("int-int", "-INT -INT"), ("term-int", "-TERM -INT")] {
        let out = dir.join(case);
        let child = run(&out).spawn(Stdio::null());
        // Once the first groups are under way (their logs are open).
        let started = std::time::Instant::now();
        while !out.join("logs").exists() {
            assert!(started.elapsed() < Duration::from_secs(60), "{case}: the run never started");
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(300));
        // Both signals from one process, one right after the other.
        let (first, second) = signals.split_once(' ').unwrap();
        let pid = child.id().to_string();
        let script = format!("kill {first} {pid}; kill {second} {pid}");
        assert!(std::process::Command::new("sh").args(["-c", &script]).status().unwrap().success());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        // Two at once may come in either order: the one the run stopped
        // for is named, and gives the exit status.
        let last = err.lines().last().unwrap_or_default();
        let (name, code) = if last.contains("SIGTERM") { ("SIGTERM", 143) } else { ("SIGINT", 130) };
        assert_eq!(o.status.code(), Some(code), "{case}: {err}");
        assert!(
            last.starts_with(&format!("imsim: interrupted by {name}: every group's state is saved")),
            "{case}: {err}"
        );
        assert!(!err.contains("error"), "{case}: an interruption, not an error: {err}");
        // Every group that started is in the checkpoint; the resume goes on
        // from it (not from the start) and ends with the uninterrupted files.
        let manifest = out.join("checkpoint/manifest.json");
        assert!(manifest.exists(), "{case}: {err}");
        let groups = std::fs::read_dir(out.join("checkpoint")).unwrap().count() - 1;
        assert!(groups >= 2, "{case}: {groups} group files");
        imsim(["resume", out.to_str().unwrap()]).ok();
        assert_same_files(&reference, &out, &format!("after {case} and the resume"));
    }
}

/// A checkpoint that never ends (its group's file is a FIFO nobody reads,
/// as a hung disk would hold it): the second SIGINT says it waits for it,
/// the third exits at once with 130 and says the checkpoint is lost; the
/// resume goes on from the groups that were saved, runs the lost one from
/// its start, and ends with the uninterrupted run's files.
#[test]
fn issue_38_a_third_signal_exits_at_once_and_the_resume_restarts_what_was_lost() {
    use std::io::{BufRead, BufReader};
    let dir = scratch("issue-38-third-signal");
    let run = |out: &Path| {
        imsim("run --condition tp --replications 2 --group-size 1 --threads 2 --trials 300000".split(' '))
            .args(["--out", out.to_str().unwrap()])
    };
    let reference = dir.join("reference");
    run(&reference).ok();
    let out = dir.join("out");
    let mut child = run(&out).spawn(Stdio::null());
    let started = std::time::Instant::now();
    while !out.join("logs").exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "the run never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    let fifo = out.join("checkpoint/group-00000.ckpt.tmp");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    send_signal(child.id(), "INT");
    std::thread::sleep(Duration::from_millis(200));
    send_signal(child.id(), "INT");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines().map_while(|l| l.ok());
    let again = lines.next().unwrap_or_default();
    assert!(again.starts_with("imsim: SIGINT again: finishing the checkpoint"), "{again}");
    send_signal(child.id(), "INT");
    let third = lines.next().unwrap_or_default();
    assert!(
        third
            .starts_with("imsim: SIGINT a third time: exiting at once; the checkpoint being written is lost")
    );
    let waited = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if waited.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("the third signal did not end the process");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(status.code(), Some(130));
    assert_eq!(lines.count(), 0, "nothing after the third signal's line");
    // Group 1 was saved, group 0's checkpoint was lost with the FIFO.
    assert!(
        out.join("checkpoint/group-00001.ckpt").exists() && !out.join("checkpoint/group-00000.ckpt").exists()
    );
    std::fs::remove_file(&fifo).unwrap();
    imsim(["resume", out.to_str().unwrap()]).ok();
    assert_same_files(&reference, &out, "after a third signal and the resume");
}
