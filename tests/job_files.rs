//! A job's files, whoever reads or writes near them (issue 38): `imsim
//! export --out` never writes over a file of the job, a special file, or
//! an existing file without `--force`; `export` and `merge` refuse a log of
//! another run (another run length, configuration or replication) put in
//! a job's `logs/`; and `experiment.json` does not depend on how the
//! experiment file's path was spelled.

use crate::common::{files_under, imsim, scratch, stderr};
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};

fn ok(args: &[&str]) -> std::process::Output {
    let out = imsim(args);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    out
}

/// A one-line refusal, exit 2, naming `what`.
fn refused(o: &std::process::Output, what: &str, case: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{case}: {e}");
    assert_eq!(e.lines().count(), 1, "{case}: one line: {e}");
    assert!(e.contains(what), "{case}: expected {what:?} in {e}");
}

/// Every file under `dir` with its bytes, but the lock (it holds the pid
/// of its last holder).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n != "imsim.lock"))
        .map(|p| (p.clone(), std::fs::read(&p).unwrap()))
        .collect()
}

/// A run of 2 replications of `trials` trials, `extra` arguments after.
fn run(out: &Path, trials: &str, extra: &[&str]) {
    let mut args = vec!["run", "--condition", "sap", "--replications", "2", "--trials", trials];
    args.extend(["--threads", "1", "--force", "--out", out.to_str().unwrap()]);
    args.extend(extra);
    ok(&args);
}

#[test]
fn issue_38_export_out_never_replaces_a_file_of_the_job_or_a_special_file() {
    let dir = scratch("issue-38-export-out");
    let job = dir.join("job");
    run(&job, "300", &[]);
    let before = snapshot(&job);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let export = |out: &str, extra: &[&str]| {
        let mut args = vec!["export", job.to_str().unwrap(), "--out", out];
        args.extend(extra);
        imsim(&args)
    };
    // The job's own files, by any name: direct, through `..`, through a
    // link to the directory, a symbolic link and a hard link to them; and
    // a new file inside the job's directory.
    std::os::unix::fs::symlink(&job, dir.join("alias")).unwrap();
    std::os::unix::fs::symlink(job.join("results.json"), dir.join("link.json")).unwrap();
    std::fs::hard_link(job.join("replications.csv"), dir.join("hard.csv")).unwrap();
    let log = "logs/sap/lr-0.05/rep-1.mcap";
    for out in [
        s(&job.join("replications.csv")),
        s(&job.join("results.json")),
        s(&job.join(log)),
        s(&job.join("logs/sap/../sap/lr-0.05/rep-0.mcap")),
        s(&dir.join("alias/results.json")),
        s(&job.join("new.parquet")),
    ] {
        refused(&export(&out, &["--force"]), "inside the job's directory", &out);
    }
    for out in [s(&dir.join("link.json")), s(&dir.join("hard.csv"))] {
        refused(&export(&out, &["--force"]), "is a file of the job", &out);
    }
    // Special files: never replaced, with or without --force.
    let fifo = dir.join("fifo");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for out in ["/dev/null", fifo.to_str().unwrap()] {
        refused(&export(out, &["--force"]), "not a regular file", out);
    }
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    refused(&export(dir.to_str().unwrap(), &[]), "is a directory", "a directory");
    // An existing regular file: only with --force.
    let elsewhere = dir.join("table.parquet");
    std::fs::write(&elsewhere, b"mine").unwrap();
    refused(&export(&s(&elsewhere), &[]), "exists: add --force", "existing");
    assert_eq!(std::fs::read(&elsewhere).unwrap(), b"mine");
    ok(&["export", &s(&job), "--out", &s(&elsewhere), "--force"]);
    assert_eq!(std::fs::read(&elsewhere).unwrap(), std::fs::read(job.join("evaluations.parquet")).unwrap());
    // The export's own files in the job's directory are its to write.
    ok(&["export", &s(&job), "--out", &s(&job.join("evaluations.parquet"))]);
    ok(&["export", &s(&job), "--format", "csv"]);
    std::fs::remove_file(job.join("evaluations.csv")).unwrap();
    assert!(snapshot(&job) == before, "the job's files are untouched");
}

#[test]
fn issue_38_export_and_merge_refuse_a_log_of_another_run() {
    let dir = scratch("issue-38-foreign-log");
    let job = dir.join("job");
    run(&job, "300", &[]);
    let log = "logs/sap/lr-0.05/rep-1.mcap";
    // The same replication (condition, η_p, index, seed) run otherwise: a
    // longer run, another configuration; and another replication's log.
    let longer = dir.join("longer");
    run(&longer, "400", &[]);
    let other_config = dir.join("tau");
    run(&other_config, "300", &["--set", "selector.tau=0.05"]);
    let original = std::fs::read(job.join(log)).unwrap();
    for (from, says) in [
        (longer.join(log), "a run of 400 trials, not 300"),
        (other_config.join(log), "another configuration: selector.tau = 0.05, not 0.01"),
        (job.join("logs/sap/lr-0.05/rep-0.mcap"), "the log of sap η_p=0.05 #0"),
    ] {
        std::fs::copy(&from, job.join(log)).unwrap();
        let got = imsim(&["export", job.to_str().unwrap(), "--format", "csv"]);
        refused(&got, says, &from.display().to_string());
        assert!(stderr(&got).contains(&job.join(log).display().to_string()), "names the file");
        assert!(!job.join("evaluations.csv").exists());
    }
    std::fs::write(job.join(log), &original).unwrap();
    ok(&["export", job.to_str().unwrap(), "--format", "csv"]);

    // merge: a shard's log replaced by the same replication's of a longer shard.
    let spec = dir.join("e.toml");
    std::fs::write(&spec, "seed = 3\ntrials = 300\nreplications = 2\n[[cells]]\ncondition = \"tp\"\n")
        .unwrap();
    let shard = |out: &Path, k: u32, trials: &str| {
        let (f, o) = (spec.to_str().unwrap(), out.to_str().unwrap());
        ok(&[
            "experiment",
            f,
            "--shard",
            &format!("{k}/2"),
            "--trials",
            trials,
            "--threads",
            "1",
            "--out",
            o,
        ]);
    };
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    shard(&a, 1, "300");
    shard(&b, 2, "300");
    shard(&c, 2, "400");
    let tp = "logs/tp/lr-0.05/rep-1.mcap";
    std::fs::copy(c.join(tp), b.join(tp)).unwrap();
    let merged = dir.join("merged");
    let got = imsim(&["merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    refused(&got, "a run of 400 trials, not 300", "merge");
    assert!(!merged.exists());
}

#[test]
fn issue_38_experiment_json_does_not_depend_on_how_the_path_was_spelled() {
    let dir = scratch("issue-38-spelled-path");
    std::fs::write(
        dir.join("e.toml"),
        "seed = 3\ntrials = 200\nreplications = 2\n[[cells]]\ncondition = \"tp\"\n",
    )
    .unwrap();
    let absolute = dir.join("e.toml").to_str().unwrap().to_string();
    let sub = dir.join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let experiment = |file: &str, out: &str, extra: &[&str]| {
        let mut args = vec!["experiment", file, "--threads", "1", "--out", out];
        args.extend(extra);
        let o = crate::common::imsim_command().current_dir(&dir).args(&args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    experiment("e.toml", "one", &[]);
    experiment("./e.toml", "s1", &["--shard", "1/2"]);
    experiment(&absolute, "s2", &["--shard", "2/2"]);
    experiment("sub/../e.toml", "dotted", &[]);
    let merged = imsim(&[
        "merge",
        dir.join("s1").to_str().unwrap(),
        dir.join("s2").to_str().unwrap(),
        "--out",
        dir.join("merged").to_str().unwrap(),
    ]);
    assert!(merged.status.success(), "{}", stderr(&merged));
    let one = std::fs::read(dir.join("one/experiment.json")).unwrap();
    for other in ["merged", "dotted", "s1", "s2"] {
        assert!(std::fs::read(dir.join(other).join("experiment.json")).unwrap() == one, "{other}");
    }
}
