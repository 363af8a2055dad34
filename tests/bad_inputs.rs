//! The bad-input corpus: every file in `tests/bad-inputs/` is a broken
//! configuration whose first line says `# expect: <the error it must give>`.
//! `tests/bad-inputs/experiments/` holds broken experiment files the same way.
//! Each must fail with exit code 2 and exactly one line on stderr that names
//! the file and contains the expected text; nothing may panic. Bad
//! command-line arguments are checked the same way.

use crate::common::{imsim, scratch, stderr};
use std::path::PathBuf;

/// The files of a corpus directory with their expected errors.
fn corpus(dir: &str) -> Vec<(PathBuf, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let bytes = std::fs::read(&path).unwrap();
            let first = String::from_utf8_lossy(bytes.split(|&b| b == b'\n').next().unwrap()).into_owned();
            let expect =
                first.strip_prefix("# expect: ").unwrap_or_else(|| panic!("{path:?}: no expect line"));
            (path, expect.to_string())
        })
        .collect()
}

fn assert_input_error(args: &[&str], expected: &str, context: &str) {
    let out = imsim(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{context}: exit code; stderr: {err}");
    assert!(err.starts_with("imsim: error: "), "{context}: {err}");
    assert!(err.contains(expected), "{context}: expected {expected:?} in {err:?}");
    assert_eq!(err.trim_end().lines().count(), 1, "{context}: one line: {err:?}");
    assert!(!err.contains("panicked"), "{context}: {err}");
}

#[test]
fn every_broken_config_in_the_corpus_gets_its_one_line_error() {
    let cases = corpus("tests/bad-inputs");
    assert!(cases.len() >= 30, "the corpus holds {} files", cases.len());
    let out = scratch("bad-inputs");
    let out = out.to_str().unwrap();
    for (path, expected) in &cases {
        let file = path.to_str().unwrap();
        let args = ["run", "--config", file, "--replications", "1", "--trials", "1", "--out", out, "--force"];
        let name = path.file_name().unwrap().to_str().unwrap();
        assert_input_error(&args, expected, name);
        assert!(stderr(&imsim(&args)).contains(name), "{name}: the error names the file");
    }
}

#[test]
fn every_broken_experiment_file_in_the_corpus_gets_its_one_line_error() {
    let cases = corpus("tests/bad-inputs/experiments");
    assert!(cases.len() >= 15, "the corpus holds {} files", cases.len());
    let out = scratch("bad-experiments");
    let out = out.to_str().unwrap();
    for (path, expected) in &cases {
        let name = path.file_name().unwrap().to_str().unwrap();
        let args = ["experiment", path.to_str().unwrap(), "--out", out, "--force"];
        assert_input_error(&args, &format!("{name}: {expected}"), name);
    }
}

#[test]
fn bad_arguments_get_one_line_errors() {
    let dir = scratch("bad-args");
    let done = dir.join("done");
    std::fs::create_dir_all(&done).unwrap();
    std::fs::write(done.join("results.json"), "{}").unwrap();
    let done = done.to_str().unwrap();
    let cases: [(&[&str], &str); 14] = [
        (
            &["run", "--shard", "0/2"],
            "invalid value '0/2' for '--shard <K/N>': expected K/N with 1 <= K <= N",
        ),
        (&["run", "--shard", "3/2"], "invalid value '3/2' for '--shard <K/N>'"),
        (&["run", "--shard", "half"], "invalid value 'half' for '--shard <K/N>'"),
        (
            &["run", "--replications", "2", "--shard", "1/3"],
            "--shard must be K/N with 1 <= K <= N <= replications (2), got 1/3",
        ),
        (&["run", "--threads", "0"], "invalid value '0' for '--threads"),
        (&["run", "--group-size", "0"], "invalid value '0' for '--group-size"),
        (&["run", "--replications", "0"], "invalid value '0' for '--replications"),
        (&["run", "--condition", "tp4"], "unknown condition 'tp4'"),
        (&["run", "--trials"], "a value is required for '--trials"),
        (&["run", "--frobnicate"], "unexpected argument '--frobnicate'"),
        (&["run", "--predictor-lr=NaN"], "--predictor-lr must be in [0, 1], got NaN"),
        (&["run", "--set", "selector.tau"], "--set selector.tau: expected key=value"),
        (
            &["run", "--trials", "10", "--out", done],
            "already holds the results of `imsim run` (results.json); pass --force",
        ),
        (&["calibrate", "--seeds", "0"], "invalid value '0' for '--seeds"),
    ];
    for (args, expected) in cases {
        assert_input_error(args, expected, &args.join(" "));
    }
}

#[test]
fn an_output_directory_that_cannot_be_written_is_a_clear_error() {
    let out = imsim(&["run", "--trials", "10", "--replications", "1", "--out", "/proc/imsim-cannot-write"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot create output directory /proc/imsim-cannot-write"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1);
}
