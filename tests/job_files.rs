//! A job's files, whoever reads or writes near them (issue 38): `imsim
//! export --out` never writes over a file of the job, a special file, or
//! an existing file without `--force`; `export` and `merge` refuse a log of
//! another run (another run length, configuration or replication) put in
//! a job's `logs/`; a job run again with `--force` takes the table
//! `export` wrote away with the results it replaces; and `experiment.json`
//! does not depend on how the experiment file's path was spelled.

use crate::common::{every_file, experiment_file, imsim, scratch, stderr};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;

/// One cell of 2 `tp` replications of 300 trials.
const PLAIN: &str = "seed = 3\ntrials = 300\nreplications = 2\n[[cells]]\ncondition = \"tp\"\n";

/// A run of 2 replications of `trials` trials, `extra` arguments after.
fn run(out: &Path, trials: &str, extra: &[&str]) {
    let mut args = vec!["run", "--condition", "sap", "--replications", "2", "--trials", trials];
    args.extend(["--threads", "1", "--force", "--out", out.to_str().unwrap()]);
    imsim(args).args(extra).ok();
}

#[test]
fn issue_38_export_out_never_replaces_a_file_of_the_job_or_a_special_file() {
    let dir = scratch("issue-38-export-out");
    let job = dir.join("job");
    run(&job, "300", &[]);
    let before = every_file(&job);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let export =
        |out: &str, extra: &[&str]| imsim(["export", job.to_str().unwrap(), "--out", out]).args(extra);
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
        export(&out, &["--force"]).refused(2, "inside the job's directory");
    }
    for out in [s(&dir.join("link.json")), s(&dir.join("hard.csv"))] {
        export(&out, &["--force"]).refused(2, "is a file of the job");
    }
    // Special files: never replaced, with or without --force.
    let fifo = dir.join("fifo");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for out in ["/dev/null", fifo.to_str().unwrap()] {
        export(out, &["--force"]).refused(2, "not a regular file");
    }
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    export(dir.to_str().unwrap(), &[]).refused(2, "is a directory");
    // An existing regular file: only with --force.
    let elsewhere = dir.join("table.parquet");
    std::fs::write(&elsewhere, b"mine").unwrap();
    export(&s(&elsewhere), &[]).refused(2, "exists: add --force");
    assert_eq!(std::fs::read(&elsewhere).unwrap(), b"mine");
    imsim(["export", &s(&job), "--out", &s(&elsewhere), "--force"]).ok();
    assert_eq!(std::fs::read(&elsewhere).unwrap(), std::fs::read(job.join("evaluations.parquet")).unwrap());
    // The export's own files in the job's directory are its to write.
    imsim(["export", &s(&job), "--out", &s(&job.join("evaluations.parquet"))]).ok();
    imsim(["export", &s(&job), "--format", "csv"]).ok();
    std::fs::remove_file(job.join("evaluations.csv")).unwrap();
    assert!(every_file(&job) == before, "the job's files are untouched");
}

#[test]
fn force_takes_the_exported_table_away_with_the_results_it_replaces() {
    let dir = scratch("force-export");
    let job = dir.join("job");
    run(&job, "300", &[]);
    imsim(["export", job.to_str().unwrap(), "--format", "csv"]).ok();
    let mut args = vec!["run", "--condition", "sap", "--replications", "2", "--trials", "400"];
    args.extend(["--threads", "1", "--force", "--out", job.to_str().unwrap()]);
    let o = imsim(args).ok();
    assert!(!stderr(&o).contains("warning"), "nothing of the user's was left: {}", stderr(&o));
    assert!(!job.join("evaluations.csv").exists(), "the old results' table is gone with them");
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
        let err = imsim(["export", job.to_str().unwrap(), "--format", "csv"]).refused(2, says);
        assert!(err.contains(&job.join(log).display().to_string()), "names the file: {err}");
        assert!(!job.join("evaluations.csv").exists());
    }
    std::fs::write(job.join(log), &original).unwrap();
    imsim(["export", job.to_str().unwrap(), "--format", "csv"]).ok();

    // merge: a shard's log replaced by the same replication's of a longer shard.
    let spec = experiment_file(&dir, "e.toml", PLAIN);
    let shard = |out: &Path, k: u32, trials: &str| {
        imsim(["experiment", spec.to_str().unwrap(), "--shard", &format!("{k}/2"), "--trials", trials])
            .args(["--threads", "1", "--out", out.to_str().unwrap()])
            .ok();
    };
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    shard(&a, 1, "300");
    shard(&b, 2, "300");
    shard(&c, 2, "400");
    let tp = "logs/tp/lr-0.05/rep-1.mcap";
    std::fs::copy(c.join(tp), b.join(tp)).unwrap();
    let merged = dir.join("merged");
    imsim(["merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", merged.to_str().unwrap()])
        .refused(2, "a run of 400 trials, not 300");
    assert!(!merged.exists());
}

#[test]
fn issue_38_experiment_json_does_not_depend_on_how_the_path_was_spelled() {
    let dir = scratch("issue-38-spelled-path");
    let absolute =
        experiment_file(&dir, "e.toml", &PLAIN.replace("300", "200")).to_str().unwrap().to_string();
    let sub = dir.join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let experiment = |file: &str, out: &str, extra: &[&str]| {
        imsim(["experiment", file, "--threads", "1", "--out", out]).args(extra).current_dir(&dir).ok();
    };
    experiment("e.toml", "one", &[]);
    experiment("./e.toml", "s1", &["--shard", "1/2"]);
    experiment(&absolute, "s2", &["--shard", "2/2"]);
    experiment("sub/../e.toml", "dotted", &[]);
    let [s1, s2, merged] = ["s1", "s2", "merged"].map(|d| dir.join(d).to_str().unwrap().to_string());
    imsim(["merge", &s1, &s2, "--out", &merged]).ok();
    let one = std::fs::read(dir.join("one/experiment.json")).unwrap();
    for other in ["merged", "dotted", "s1", "s2"] {
        assert!(std::fs::read(dir.join(other).join("experiment.json")).unwrap() == one, "{other}");
    }
}
