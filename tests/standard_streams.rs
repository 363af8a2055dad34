//! The standard streams (issues 14 and 23): a closed or full stdout loses
//! no result and never panics (`run`, `inspect` and `plot` piped to `head
//! -0`; `> /dev/full` is one line, exit 1, after the results are written);
//! `inspect` reads a log from a pipe as from its file.

use crate::common::{SMALL_RUN, assert_refused, imsim, quick_run, results, scratch, small_run, stderr};
use std::process::Stdio;

#[test]
fn a_closed_or_full_stdout_loses_no_result_and_never_panics() {
    let dir = scratch("rel-stdout");
    let reference = dir.join("reference");
    small_run(&reference, &[]).ok();
    let (rows, _) = results(&reference);

    // `imsim run ... | head -0`: the reader is gone before anything is printed.
    let piped = dir.join("piped");
    let mut child =
        imsim(SMALL_RUN.split(' ')).args(["--out", piped.to_str().unwrap()]).spawn(Stdio::piped());
    drop(child.stdout.take());
    let ended = child.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), Some(0), "quiet end: {}", stderr(&ended));
    assert_eq!(stderr(&ended), "", "nothing on stderr");
    assert_eq!(results(&piped).0, rows, "the results are written");
    assert!(piped.join("results.json").exists() && !piped.join("checkpoint").exists());

    // `imsim inspect LOG | head -0` and `imsim plot LOG | head -0`.
    let log = piped.join("logs/tp/lr-0.05/rep-0.mcap");
    for command in ["inspect", "plot"] {
        let mut child = imsim([command, log.to_str().unwrap()]).spawn(Stdio::piped());
        drop(child.stdout.take());
        let ended = child.wait_with_output().unwrap();
        assert_eq!((ended.status.code(), stderr(&ended)), (Some(0), String::new()), "{command}");
    }

    // `> /dev/full`: the results are written, then one line, exit 1.
    let full = dir.join("full");
    let dev_full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let ended =
        imsim(SMALL_RUN.split(' ')).args(["--out", full.to_str().unwrap()]).stdout_to(dev_full).output();
    assert_refused(&ended, 1, "cannot write to standard output: No space left on device", "> /dev/full");
    assert_eq!(results(&full).0, rows);
    let dev_full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    imsim(["inspect", log.to_str().unwrap()]).stdout_to(dev_full).exits(1);
}

#[test]
fn inspect_reads_a_log_from_a_pipe_as_from_its_file() {
    let dir = scratch("streams-pipe");
    let out = dir.join("run");
    quick_run(&out, &[]).ok();
    let log = out.join("logs/tp/lr-0.05/rep-0.mcap");
    let direct = imsim(["inspect", log.to_str().unwrap()]).stdout();
    let piped = imsim(["inspect", "/dev/stdin"]).stdin(std::fs::File::open(&log).unwrap()).stdout();
    let body = |o: &str| o.lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&piped), body(&direct), "the same log through a pipe");
}
