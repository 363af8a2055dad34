//! The bad-input corpus: every file in `tests/bad-inputs/` is a broken
//! configuration whose first line says `# expect: <the error it must give>`.
//! `tests/bad-inputs/experiments/` holds broken experiment files the same way.
//! Each must fail with exit code 2 and exactly one line on stderr that names
//! the file and contains the expected text; nothing may panic. Bad
//! command-line arguments are checked the same way, and so are a bad
//! `IMSIM_ISA` (issue 23) and huge values (issue 14), each refused with its
//! range, the costliest accepted evaluation still stopped by one Ctrl-C.

use crate::common::{imsim, scratch, send_signal};
use std::path::PathBuf;
use std::process::Stdio;
use std::time::{Duration, Instant};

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
        let err = imsim(args).refused(2, expected);
        assert!(err.contains(name), "{name}: the error names the file: {err}");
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
        imsim(args).refused(2, &format!("{name}: {expected}"));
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
        imsim(args).refused(2, expected);
    }
}

#[test]
fn an_output_directory_that_cannot_be_written_is_a_clear_error() {
    imsim(["run", "--trials", "10", "--replications", "1", "--out", "/proc/imsim-cannot-write"])
        .refused(1, "cannot create output directory /proc/imsim-cannot-write");
}

#[test]
fn a_bad_instruction_set_is_one_line_and_exit_2() {
    let dir = scratch("issue-23-isa");
    // Every refusal lists the names this build accepts (issue 38); a name
    // of another target says that it is one.
    let (other, accepted) = if cfg!(target_arch = "x86_64") {
        ("portable", "accepts avx512, avx2 or sse2")
    } else {
        ("avx2", "accepts portable")
    };
    for (value, expect) in [
        ("garbage", "IMSIM_ISA=garbage: \"garbage\" is not an instruction set"),
        ("sse", "IMSIM_ISA=sse: \"sse\" is not an instruction set"),
        (other, &*format!("IMSIM_ISA={other}: `{other}` is the form of other targets")),
    ] {
        let out = dir.join(value);
        let e = imsim(["run", "--replications", "1", "--trials", "10", "--out", out.to_str().unwrap()])
            .env("IMSIM_ISA", value)
            .refused(2, expect);
        assert!(e.contains(accepted), "{value}: {e}");
        assert!(!out.exists(), "{value}: nothing was written");
    }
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
        imsim(["run", "--out", o]).args(extra).refused(2, expected);
    }
    imsim(["experiment", "--replications", "4294967295", "--trials", "1", "--out", o])
        .refused(2, "replications would need about");
    // A 5 MB value in a config file is echoed cut short, on one line.
    let config = dir.join("huge.toml");
    std::fs::write(&config, format!("[arm]\nstart = \"{}\"\n", "x".repeat(5_000_000))).unwrap();
    let err = imsim(["run", "--config", config.to_str().unwrap(), "--out", o]).refused(2, "more bytes");
    assert!(err.len() < 8192, "{} bytes", err.len());

    // The most expensive accepted evaluation (1,000 trials × 20 moves, every
    // trial): one SIGINT stops it, with a checkpoint.
    let costly = "run --replications 2 --trials 400 --group-size 2 --threads 1 --set evaluation.trials=1000 \
        --set evaluation.every=1 --checkpoint-every 1";
    let mut child = imsim(costly.split_whitespace()).args(["--out", o]).spawn(Stdio::null());
    let start = Instant::now();
    while !out.join("checkpoint/group-00000.ckpt").exists() {
        assert!(start.elapsed() < Duration::from_secs(300), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    send_signal(child.id(), "INT");
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130), "{err}");
    assert!(err.contains("imsim resume"), "{err}");
}
