//! Issue 14, "Reliability, round two": one test per class of hostile input
//! that used to panic, hang, write outside `--out` or lose finished work —
//! closed or full stdout, a second process in the same directory, a deleted
//! log of a finished group, path-escaping names, corrupted log bytes,
//! tampered manifests, huge values (with an interrupt) and overlong values.
//! The data-driven part lives in `tests/bad-inputs/` (`manifests/`: one
//! tampering of a checkpoint manifest per file).

use crate::common::{imsim, results, scratch, stderr};
use imsim::log::read_log;
use imsim::outdir::lock::OutputLock;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A small run: two groups of two `tp` replications, checkpoints every 100 trials.
fn small(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", "--replications", "4", "--trials", "600", "--group-size", "2"];
    args.extend(["--checkpoint-every", "100", "--force", "--out", out.to_str().unwrap()]);
    args.extend(extra);
    imsim(&args)
}

/// The one-line, exit-2 error every bad input must give.
fn assert_refused(out: &Output, expected: &str, context: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{context}: {err}");
    assert!(
        err.starts_with("imsim: error: ") && err.contains(expected),
        "{context}: {expected:?} in {err:?}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{context}: one line: {err:?}");
    assert!(!err.contains("panicked"), "{context}: {err}");
}

fn spawn(args: &[&str], stdout: Stdio) -> Child {
    Command::new(env!("CARGO_BIN_EXE_imsim"))
        .args(args)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn imsim")
}

#[test]
fn a_closed_or_full_stdout_loses_no_result_and_never_panics() {
    let dir = scratch("rel-stdout");
    let reference = dir.join("reference");
    assert!(small(&reference, &[]).status.success());
    let (rows, _) = results(&reference);

    // `imsim run ... | head -0`: the reader is gone before anything is printed.
    let piped = dir.join("piped");
    let mut args = vec!["run", "--replications", "4", "--trials", "600", "--group-size", "2"];
    args.extend(["--checkpoint-every", "100", "--out", piped.to_str().unwrap()]);
    let mut child = spawn(&args, Stdio::piped());
    drop(child.stdout.take());
    let ended = child.wait_with_output().unwrap();
    assert_eq!(ended.status.code(), Some(0), "quiet end: {}", stderr(&ended));
    assert_eq!(stderr(&ended), "", "nothing on stderr");
    assert_eq!(results(&piped).0, rows, "the results are written");
    assert!(piped.join("results.json").exists() && !piped.join("checkpoint").exists());

    // `imsim inspect LOG | head -0` and `imsim plot LOG | head -0`.
    let log = piped.join("logs/tp/lr-0.05/rep-0.mcap");
    for command in ["inspect", "plot"] {
        let mut child = spawn(&[command, log.to_str().unwrap()], Stdio::piped());
        drop(child.stdout.take());
        let ended = child.wait_with_output().unwrap();
        assert_eq!((ended.status.code(), stderr(&ended)), (Some(0), String::new()), "{command}");
    }

    // `> /dev/full`: the results are written, then one line, exit 1.
    let full = dir.join("full");
    let mut args = vec!["run", "--replications", "4", "--trials", "600", "--group-size", "2"];
    args.extend(["--checkpoint-every", "100", "--out", full.to_str().unwrap()]);
    let dev_full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let ended = spawn(&args, Stdio::from(dev_full)).wait_with_output().unwrap();
    let err = stderr(&ended);
    assert_eq!(ended.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write to standard output: No space left on device"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert_eq!(results(&full).0, rows);
    let dev_full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let inspected =
        spawn(&["inspect", log.to_str().unwrap()], Stdio::from(dev_full)).wait_with_output().unwrap();
    assert_eq!(inspected.status.code(), Some(1), "{}", stderr(&inspected));
}

/// Waits until `dir`'s lock file names `pid` (the holder has the lock).
fn wait_for_lock(dir: &Path, pid: u32) {
    let start = Instant::now();
    let file = dir.join(imsim::outdir::lock::LOCK_FILE);
    while !std::fs::read_to_string(&file).is_ok_and(|s| s.trim() == pid.to_string()) {
        assert!(start.elapsed() < Duration::from_secs(120), "the lock was never taken");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn signal(pid: u32, name: &str) {
    let sent = Command::new("sh").args(["-c", &format!("kill -{name} {pid}")]).status().unwrap();
    assert!(sent.success());
}

#[test]
fn a_second_process_in_a_directory_is_refused_naming_the_first() {
    let dir = scratch("rel-lock");
    let reference = dir.join("reference");
    assert!(small(&reference, &[]).status.success());
    let expected = results(&reference);

    // A holder (this test) keeps run, experiment and resume out.
    let held = dir.join("held");
    let lock = OutputLock::acquire(&held).unwrap();
    let holder = format!("in use by another imsim (pid {})", std::process::id());
    assert_refused(&small(&held, &[]), &holder, "run");
    let experiment =
        imsim(&["experiment", "--trials", "10", "--replications", "1", "--out", held.to_str().unwrap()]);
    assert_refused(&experiment, &holder, "experiment");
    assert_refused(&imsim(&["resume", held.to_str().unwrap()]), &holder, "resume");
    drop(lock);
    assert!(small(&held, &[]).status.success(), "free once released");

    // Two resumes of one interrupted run: the second is refused, the first
    // (stopped while the second tries, so no timing matters) finishes it.
    let out = dir.join("interrupted");
    assert_eq!(small(&out, &["--halt-after", "500"]).status.code(), Some(130));
    let d = out.to_str().unwrap();
    let first = spawn(&["resume", d], Stdio::null());
    wait_for_lock(&out, first.id());
    signal(first.id(), "STOP");
    let second = imsim(&["resume", d]);
    signal(first.id(), "CONT");
    assert_refused(&second, &format!("in use by another imsim (pid {})", first.id()), "second resume");
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "{}", stderr(&first));
    assert_eq!(results(&out), expected, "nothing lost, nothing corrupted");

    // A holder killed with -9 leaves no stale lock.
    assert_eq!(small(&out, &["--halt-after", "500"]).status.code(), Some(130));
    let killed = spawn(&["resume", d], Stdio::null());
    wait_for_lock(&out, killed.id());
    signal(killed.id(), "KILL");
    assert_eq!(killed.wait_with_output().unwrap().status.code(), None);
    let resumed = imsim(&["resume", d]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(results(&out), expected);
}

/// Each file of `tests/bad-inputs/manifests/`: `# expect: ...`, then
/// `pointer = "/job/..."` and `value = ...` (TOML), the JSON pointer into
/// `manifest.json` to overwrite and its new value; without `value`, the key is removed.
fn manifest_corpus() -> Vec<(String, String, Option<serde_json::Value>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/bad-inputs/manifests");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).unwrap();
            let expect = text.lines().next().and_then(|l| l.strip_prefix("# expect: ")).unwrap().to_string();
            let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{path:?}: {e}"));
            let pointer = table["pointer"].as_str().unwrap().to_string();
            let value = table.get("value").map(|v| serde_json::to_value(v).unwrap());
            (expect, pointer, value)
        })
        .collect()
}

#[test]
fn a_tampered_manifest_is_refused_and_the_checkpoints_stay_usable() {
    let dir = scratch("rel-manifest");
    let reference = dir.join("reference");
    assert!(small(&reference, &[]).status.success());
    let expected = results(&reference);
    let out = dir.join("interrupted");
    assert_eq!(small(&out, &["--halt-after", "800", "--threads", "2"]).status.code(), Some(130));
    // Group 0 always has its checkpoint; group 1 only if it had started when
    // the halt stopped every group (under load it may not have: issue 13's race).
    assert!(out.join("checkpoint/group-00000.ckpt").exists());
    let manifest = out.join("checkpoint/manifest.json");
    let original = std::fs::read_to_string(&manifest).unwrap();
    let cases = manifest_corpus();
    assert!(cases.len() >= 10, "{} cases", cases.len());
    for (expect, pointer, value) in &cases {
        let mut json: serde_json::Value = serde_json::from_str(&original).unwrap();
        let (parent, key) = pointer.rsplit_once('/').unwrap();
        let slot = json.pointer_mut(parent).unwrap_or_else(|| panic!("{pointer}"));
        match value {
            Some(v) => slot[key] = v.clone(),
            None => {
                slot.as_object_mut().unwrap().remove(key);
            }
        }
        std::fs::write(&manifest, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
        let resumed = imsim(&["resume", out.to_str().unwrap()]);
        assert_refused(&resumed, expect, pointer);
        assert!(out.join("checkpoint/group-00000.ckpt").exists(), "{pointer}: the checkpoints are kept");
        assert!(!out.join("results.json").exists(), "{pointer}: nothing was written");
    }
    // Another run's (valid) manifest does not belong to these checkpoints.
    let other = dir.join("other");
    let args = ["--halt-after", "300", "--threads", "1", "--seed", "2"];
    assert_eq!(small(&other, &args).status.code(), Some(130));
    std::fs::copy(other.join("checkpoint/manifest.json"), &manifest).unwrap();
    assert_refused(&imsim(&["resume", out.to_str().unwrap()]), "belongs to another job", "swapped manifest");
    std::fs::write(&manifest, &original).unwrap();
    let resumed = imsim(&["resume", out.to_str().unwrap()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(results(&out), expected, "the untouched checkpoints finish the run");
}

#[test]
fn resume_checks_the_logs_of_finished_worlds_and_rebuilds_or_refuses() {
    let dir = scratch("rel-finished-logs");
    let reference = dir.join("reference");
    let run = |out: &Path, extra: &[&str]| {
        // Seed 4: group 0's longest replication makes 4,510 moves, group 1's 6,372.
        let mut args = vec!["--log", "trials", "--threads", "1", "--seed", "4"];
        args.extend(extra);
        small(out, &args)
    };
    assert!(run(&reference, &[]).status.success());
    let expected = results(&reference);
    // Group 0 (replications 0, 1) makes about as many moves as its longer
    // replication; on one thread, stopping each group 50 moves later
    // leaves group 0 finished and group 1 under way.
    let header: Vec<&str> = expected.0.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "moves").unwrap();
    let moves: Vec<u64> =
        expected.0.lines().skip(1).map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect();
    let (group0, group1) = (moves[0].max(moves[1]), moves[2].max(moves[3]));
    assert!(group0 + 100 < group1, "group 1 must outlast group 0 ({group0}, {group1})");
    let halt = (group0 + 50).to_string();
    let finished = |name: &str| {
        let out = dir.join(name);
        assert_eq!(run(&out, &["--halt-after", &halt]).status.code(), Some(130));
        let log = out.join("logs/tp/lr-0.05/rep-1.mcap");
        assert!(read_log(&log).is_ok(), "group 0's logs are complete");
        (out, log)
    };
    // Deleted or emptied: the messages are gone; refused, naming the file.
    for (name, damage) in [("deleted", 0), ("emptied", 1), ("cut-in-half", 2)] {
        let (out, log) = finished(name);
        let bytes = std::fs::read(&log).unwrap();
        match damage {
            0 => std::fs::remove_file(&log).unwrap(),
            1 => std::fs::write(&log, b"").unwrap(),
            // Cut in the middle of its last chunk: messages are lost.
            _ => {
                let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
                let last = summary.chunk_indexes.iter().max_by_key(|c| c.chunk_start_offset).unwrap();
                let cut = (last.chunk_start_offset + last.chunk_length / 2) as usize;
                std::fs::write(&log, &bytes[..cut]).unwrap()
            }
        }
        let resumed = imsim(&["resume", out.to_str().unwrap()]);
        assert_refused(&resumed, "rep-1.mcap, the log of a replication that had finished", name);
        assert!(
            out.join("checkpoint").exists() && !out.join("results.json").exists(),
            "{name}: nothing lost"
        );
        std::fs::write(&log, &bytes).unwrap();
        let resumed = imsim(&["resume", out.to_str().unwrap()]);
        assert!(resumed.status.success(), "{name}, restored: {}", stderr(&resumed));
        assert_eq!(results(&out), expected, "{name}");
    }
    // Only the summary lost (the file cut at its data end): rebuilt from the messages.
    let (out, log) = finished("no-summary");
    let bytes = std::fs::read(&log).unwrap();
    let summary = imsim_mcap_summary_start(&bytes);
    std::fs::write(&log, &bytes[..summary]).unwrap();
    assert!(read_log(&log).is_err());
    let resumed = imsim(&["resume", out.to_str().unwrap()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(results(&out), expected, "the rebuilt log holds the same messages");
}

/// Where an MCAP file's summary section starts (from its footer).
fn imsim_mcap_summary_start(bytes: &[u8]) -> usize {
    // Footer: opcode, length, summary_start (u64), summary_offset_start, crc; then the magic.
    let footer = bytes.len() - 8 - (1 + 8 + 8 + 8 + 4);
    u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize
}

#[test]
fn every_single_byte_corruption_of_a_log_is_refused() {
    let dir = scratch("rel-crc");
    assert!(
        imsim(&["run", "--replications", "1", "--trials", "300", "--out", dir.to_str().unwrap()])
            .status
            .success()
    );
    let log = dir.join("logs/tp/lr-0.05/rep-0.mcap");
    let good = std::fs::read(&log).unwrap();
    let digest = read_log(&log).unwrap().digest;
    let bad = dir.join("bad.mcap");
    let mut accepted = Vec::new();
    for at in 0..good.len() {
        for flip in [0x01u8, 0xff] {
            let mut bytes = good.clone();
            bytes[at] ^= flip;
            std::fs::write(&bad, &bytes).unwrap();
            if let Ok(log) = read_log(&bad) {
                accepted.push((at, flip, log.digest == digest));
            }
        }
    }
    assert_eq!(
        accepted,
        [],
        "(offset, flip, same digest) of corruptions read as valid, of {} bytes",
        good.len()
    );
    // Through the binary: one line, exit 2, for inspect and plot.
    for at in [20, good.len() / 3, good.len() / 2, good.len() - 30] {
        let mut bytes = good.clone();
        bytes[at] ^= 0x5a;
        std::fs::write(&bad, &bytes).unwrap();
        for command in ["inspect", "plot"] {
            assert_refused(
                &imsim(&[command, bad.to_str().unwrap()]),
                "bad.mcap",
                &format!("{command} at {at}"),
            );
        }
    }
}

#[test]
fn names_and_numbers_never_leave_the_output_directory_or_overflow_a_name() {
    let dir = scratch("rel-names");
    let out = dir.join("out");
    // `..` and `.` as variant names are refused before anything is written.
    for name in ["..", ".", ""] {
        let file = dir.join("e.toml");
        let text = format!(
            "trials = 10\nreplications = 1\n[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"{name}\"\n"
        );
        std::fs::write(&file, text).unwrap();
        let o = imsim(&["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_refused(&o, "variants[0].name must be", name);
        assert!(!out.exists() && !dir.join("replications.csv").exists(), "{name}: nothing written");
    }
    // η_p: bounded, −0 is 0, and tiny values get short names.
    let refused = imsim(&["run", "--predictor-lr", "1e308", "--out", out.to_str().unwrap()]);
    assert_refused(&refused, "--predictor-lr must be in [0, 1], got 1e308", "1e308");
    let run = |lr: &str, name: &str| {
        let out = dir.join(name);
        let o = imsim(&[
            "run",
            &format!("--predictor-lr={lr}"),
            "--replications",
            "2",
            "--trials",
            "50",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{lr}: {}", stderr(&o));
        out
    };
    let zero = run("0", "zero");
    let minus_zero = run("-0", "minus-zero");
    assert_eq!(results(&zero), results(&minus_zero), "−0 gives the seeds, results and paths of 0");
    assert!(minus_zero.join("logs/tp/lr-0/rep-0.mcap").exists());
    let tiny = run("1e-320", "tiny");
    assert!(tiny.join("logs/tp/lr-1e-320/rep-1.mcap").exists());
}

#[test]
fn huge_values_are_refused_with_their_range_or_stop_at_one_ctrl_c() {
    let dir = scratch("rel-huge");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (
            &["--set", "evaluation.trials=4000000000"],
            "evaluation.trials must be in [1, 1000], got 4000000000",
        ),
        (&["--set", "arm.max_moves=4294967295"], "arm.max_moves must be in [1, 1000], got 4294967295"),
        (&["--trials", "18446744073709551615"], "is not in 1..=1000000000000"),
        (&["--replications", "4294967295", "--trials", "1"], "4294967295 replications would need about"),
        (&["--set", "selector.tau\n2"], "--set selector.tau\\n2: expected key=value"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["run", "--out", o];
        args.extend(extra);
        assert_refused(&imsim(&args), expected, &extra.join(" "));
    }
    let e = imsim(&["experiment", "--replications", "4294967295", "--trials", "1", "--out", o]);
    assert_refused(&e, "replications would need about", "experiment");
    // A 5 MB value in a config file is echoed cut short, on one line.
    let config = dir.join("huge.toml");
    std::fs::write(&config, format!("[arm]\nstart = \"{}\"\n", "x".repeat(5_000_000))).unwrap();
    let o2 = imsim(&["run", "--config", config.to_str().unwrap(), "--out", o]);
    assert_refused(&o2, "more bytes", "5 MB value");
    assert!(stderr(&o2).len() < 8192, "{} bytes", stderr(&o2).len());

    // The most expensive accepted evaluation (1,000 trials × 20 moves, every
    // trial): one SIGINT stops it, with a checkpoint.
    let mut child = spawn(
        &[
            "run",
            "--replications",
            "2",
            "--trials",
            "400",
            "--group-size",
            "2",
            "--threads",
            "1",
            "--set",
            "evaluation.trials=1000",
            "--set",
            "evaluation.every=1",
            "--checkpoint-every",
            "1",
            "--out",
            o,
        ],
        Stdio::null(),
    );
    let start = Instant::now();
    while !out.join("checkpoint/group-00000.ckpt").exists() {
        assert!(start.elapsed() < Duration::from_secs(300), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(child.id(), "INT");
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130), "{err}");
    assert!(err.contains("imsim resume"), "{err}");
}
