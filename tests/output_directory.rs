//! What a command may do to an output directory (issues 14 and 23): one
//! process at a time (a second is refused naming the first, a holder
//! killed with -9 leaves no stale lock); no command overwrites another's
//! finished results without `--force`, and every refusal leaves every file
//! as it was; `--force` leaves exactly what the new command writes and the
//! user's own files; no name leaves the directory (`..` as a variant) or
//! overflows (η_p of −0 and 1e-320).

use crate::common::{
    Imsim, ONE_CELL, TWO_VARIANTS, assert_refused, experiment_file, halves, imsim, listing, merge,
    paired_experiment, quick_run, results, scratch, send_signal, small_run, snapshot, stderr,
};
use imsim::outdir::lock::OutputLock;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Waits until `dir`'s lock file names `pid` (the holder has the lock).
fn wait_for_lock(dir: &Path, pid: u32) {
    let start = Instant::now();
    let file = dir.join(imsim::outdir::layout::LOCK_FILE);
    while !std::fs::read_to_string(&file).is_ok_and(|s| s.trim() == pid.to_string()) {
        assert!(start.elapsed() < Duration::from_secs(120), "the lock was never taken");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn a_second_process_in_a_directory_is_refused_naming_the_first() {
    let dir = scratch("rel-lock");
    let reference = dir.join("reference");
    small_run(&reference, &[]).ok();
    let expected = results(&reference);

    // A holder (this test) keeps run, experiment and resume out.
    let held = dir.join("held");
    let lock = OutputLock::acquire(&held).unwrap();
    let holder = format!("in use by another imsim (pid {})", std::process::id());
    small_run(&held, &[]).refused(2, &holder);
    imsim(["experiment", "--trials", "10", "--replications", "1", "--out", held.to_str().unwrap()])
        .refused(2, &holder);
    imsim(["resume", held.to_str().unwrap()]).refused(2, &holder);
    drop(lock);
    small_run(&held, &[]).ok();

    // Two resumes of one interrupted run: the second is refused, the first
    // (stopped while the second tries, so no timing matters) finishes it.
    let out = dir.join("interrupted");
    small_run(&out, &["--halt-after", "500"]).interrupted(130);
    let d = out.to_str().unwrap();
    let first = imsim(["resume", d]).spawn(Stdio::null());
    wait_for_lock(&out, first.id());
    send_signal(first.id(), "STOP");
    let second = imsim(["resume", d]).output();
    send_signal(first.id(), "CONT");
    assert_refused(&second, 2, &format!("in use by another imsim (pid {})", first.id()), "second resume");
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "{}", stderr(&first));
    assert_eq!(results(&out), expected, "nothing lost, nothing corrupted");

    // A holder killed with -9 leaves no stale lock.
    small_run(&out, &["--halt-after", "500"]).interrupted(130);
    let killed = imsim(["resume", d]).spawn(Stdio::null());
    wait_for_lock(&out, killed.id());
    send_signal(killed.id(), "KILL");
    assert_eq!(killed.wait_with_output().unwrap().status.code(), None);
    imsim(["resume", d]).ok();
    assert_eq!(results(&out), expected);
}

#[test]
fn no_command_overwrites_another_commands_finished_results() {
    let dir = scratch("issue-23-cross");
    let plain = experiment_file(&dir, "plain.toml", ONE_CELL);
    let variants = experiment_file(&dir, "variants.toml", TWO_VARIANTS);
    let run_dir = dir.join("run");
    quick_run(&run_dir, &[]).ok();
    let exp_dir = dir.join("experiment");
    paired_experiment(&plain, &exp_dir, &[]).ok();
    let var_dir = dir.join("variants");
    paired_experiment(&variants, &var_dir, &[]).ok();
    let parts = halves(&plain, &dir);
    let merge = |out: &Path| merge(&parts, out);
    let of_run = "already holds the results of `imsim run` (results.json)";
    let of_experiment = "already holds the results of `imsim experiment` or `imsim merge` (cells.csv)";
    let of_variants = "already holds the results of `imsim experiment` (with variants) (variants.csv)";
    let of_shard = "already holds the results of `imsim experiment --shard` (shard.json)";
    type Command<'a> = Box<dyn Fn() -> Imsim + 'a>;
    let cases: Vec<(&str, &Path, Command, &str)> = vec![
        ("merge into a run", &run_dir, Box::new(|| merge(&run_dir)), of_run),
        ("merge into an experiment", &exp_dir, Box::new(|| merge(&exp_dir)), of_experiment),
        ("merge into variants", &var_dir, Box::new(|| merge(&var_dir)), of_variants),
        (
            "a shard into an experiment",
            &exp_dir,
            Box::new(|| paired_experiment(&plain, &exp_dir, &["--shard", "1/3"])),
            of_experiment,
        ),
        ("an experiment into a run", &run_dir, Box::new(|| paired_experiment(&plain, &run_dir, &[])), of_run),
        ("a run into an experiment", &exp_dir, Box::new(|| quick_run(&exp_dir, &[])), of_experiment),
        ("a run into a shard", &parts[0], Box::new(|| quick_run(&parts[0], &[])), of_shard),
        (
            "another experiment into variants",
            &var_dir,
            Box::new(|| paired_experiment(&plain, &var_dir, &[])),
            of_variants,
        ),
    ];
    for (case, target, command, what) in &cases {
        let before = snapshot(target);
        let err = command().refused(2, what);
        assert!(err.contains("pass --force"), "{case}: {err}");
        assert!(snapshot(target) == before, "{case}: a refusal changed {}", target.display());
    }
    // A resume of a finished directory says what it holds.
    for (target, what) in [(&run_dir, "`imsim run`"), (&parts[0], "`imsim experiment --shard`")] {
        imsim(["resume", s(target)])
            .refused(2, &format!("it holds the finished results of {what}: there is nothing to resume"));
    }
}

#[test]
fn force_leaves_exactly_what_the_new_command_writes() {
    let dir = scratch("issue-23-force");
    let plain = experiment_file(&dir, "plain.toml", ONE_CELL);
    let variants = experiment_file(&dir, "variants.toml", TWO_VARIANTS);
    let fresh = dir.join("fresh");
    paired_experiment(&plain, &fresh, &[]).ok();
    let parts = halves(&plain, &dir);
    for (case, over) in [("experiment", true), ("merge", false)] {
        let out = dir.join(format!("over-{case}"));
        paired_experiment(&variants, &out, &[]).ok();
        std::fs::write(out.join("notes.txt"), "mine\n").unwrap();
        // A folder of the user's that holds a `logs/` is not a variant's.
        std::fs::create_dir_all(out.join("mine/logs")).unwrap();
        std::fs::write(out.join("mine/plan.txt"), "mine too\n").unwrap();
        std::fs::write(out.join("mine/logs/keep.txt"), "and this\n").unwrap();
        let o = if over {
            paired_experiment(&plain, &out, &["--force"]).ok()
        } else {
            merge(&parts, &out).args(["--force"]).ok()
        };
        let warning = stderr(&o);
        assert!(
            warning.contains("--force left what imsim does not write")
                && warning.contains("notes.txt")
                && warning.contains("mine"),
            "{case}: {warning}"
        );
        assert_eq!(
            warning.lines().filter(|l| l.contains("warning")).count(),
            1,
            "{case}: one line: {warning}"
        );
        let mut expected = listing(&fresh);
        expected.extend(["mine/logs/keep.txt", "mine/plan.txt", "notes.txt"].map(PathBuf::from));
        expected.sort();
        assert_eq!(listing(&out), expected, "{case}: what the new command writes, and the user's files");
        assert_eq!(
            std::fs::read(out.join("cells.csv")).unwrap(),
            std::fs::read(fresh.join("cells.csv")).unwrap()
        );
    }
}

#[test]
fn names_and_numbers_never_leave_the_output_directory_or_overflow_a_name() {
    let dir = scratch("rel-names");
    let out = dir.join("out");
    // `..` and `.` as variant names are refused before anything is written.
    for name in ["..", ".", ""] {
        let text = format!(
            "trials = 10\nreplications = 1\n[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"{name}\"\n"
        );
        let file = experiment_file(&dir, "e.toml", &text);
        imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .refused(2, "variants[0].name must be");
        assert!(!out.exists() && !dir.join("replications.csv").exists(), "{name}: nothing written");
    }
    // η_p: bounded, −0 is 0, and tiny values get short names.
    imsim(["run", "--predictor-lr", "1e308", "--out", out.to_str().unwrap()])
        .refused(2, "--predictor-lr must be in [0, 1], got 1e308");
    let run = |lr: &str, name: &str| {
        let out = dir.join(name);
        imsim(["run", &format!("--predictor-lr={lr}"), "--replications", "2", "--trials", "50"])
            .args(["--out", out.to_str().unwrap()])
            .ok();
        out
    };
    let zero = run("0", "zero");
    let minus_zero = run("-0", "minus-zero");
    assert_eq!(results(&zero), results(&minus_zero), "−0 gives the seeds, results and paths of 0");
    assert!(minus_zero.join("logs/tp/lr-0/rep-0.mcap").exists());
    let tiny = run("1e-320", "tiny");
    assert!(tiny.join("logs/tp/lr-1e-320/rep-1.mcap").exists());
}
