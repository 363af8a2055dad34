//! Issue 23, item 7: `imsim experiment FILE --shard K/N --out DIR` run again
//! is idempotent, so that a scheduler (a Slurm array task, GNU parallel, a
//! Kubernetes Indexed Job) can simply re-run a task. In DIR it resumes its
//! own interrupted checkpoint, says "already finished" (exit 0, nothing
//! touched) when DIR holds it finished, and refuses (exit 2, one line,
//! nothing touched) another experiment's shard or another K/N, finished or
//! interrupted, unless `--force`. The refusals of other commands' results
//! stay as they were.

use crate::common::{Imsim, every_file, experiment_file, imsim, log_digests, scratch};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// One cell of 3 replications, no variants.
const PLAIN: &str =
    "seed = 7\ntrials = 1500\nreplications = 3\n[[cells]]\ncondition = \"sp\"\npredictor_lrs = [0.02]\n";

/// 2 variants × 2 cells × 2 replications: shard 2/3 (3..5) crosses the variants.
const VARIANTS: &str = "seed = 5\ntrials = 1000\nreplications = 2\npredictor_lrs = [0.05]\n\
    [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"random\"\n\
    [[variants]]\nname = \"a\"\n[[variants]]\nname = \"b\"\nparams = { selector.tau = 0.05 }\n";

/// `imsim experiment FILE --shard K_N --out OUT` in groups of 2 (on one
/// thread unless `extra` says), `extra` after.
fn shard(file: &Path, out: &Path, k_n: &str, extra: &[&str]) -> Imsim {
    let run = imsim(["experiment", file.to_str().unwrap(), "--shard", k_n, "--out", out.to_str().unwrap()])
        .args(["--group-size", "2"]);
    let run = if extra.contains(&"--threads") { run } else { run.args(["--threads", "1"]) };
    run.args(extra)
}

/// Every file under `dir` but the lock, with its bytes and modification time.
fn state(dir: &Path) -> Vec<(PathBuf, Vec<u8>, SystemTime)> {
    every_file(dir)
        .into_iter()
        .map(|(p, bytes)| (p.clone(), bytes, std::fs::metadata(dir.join(&p)).unwrap().modified().unwrap()))
        .collect()
}

/// Runs `run` against `dir`: refused (exit code 2, one line containing
/// `expected`), every file of `dir` as it was.
fn refused(dir: &Path, expected: &str, run: Imsim) {
    let before = state(dir);
    run.refused(2, expected);
    assert!(state(dir) == before, "a refusal leaves {} as it was", dir.display());
}

#[test]
fn a_finished_shard_run_again_is_already_finished_and_untouched() {
    let dir = scratch("idempotent-finished");
    let file = experiment_file(&dir, "v.toml", VARIANTS);
    let out = dir.join("shard-2-of-3");
    shard(&file, &out, "2/3", &[]).ok();
    assert!(out.join("a/replications.csv").exists() && out.join("b/replications.csv").exists());
    let before = state(&out);
    // The same experiment however its path is spelled, on any thread count.
    let dotted = dir.join(".").join("v.toml");
    for (path, threads) in [(file.clone(), "1"), (dotted, "2")] {
        let said = shard(&path, &out, "2/3", &["--threads", threads]).stdout();
        assert!(said.contains("shard 2/3 of this experiment is already finished"), "{said}");
        assert!(state(&out) == before, "an already finished shard is left as it was");
    }
}

#[test]
fn a_shard_of_another_experiment_or_another_part_is_refused_untouched() {
    let dir = scratch("idempotent-refused");
    let file = experiment_file(&dir, "p.toml", PLAIN);
    let out = dir.join("shard");
    shard(&file, &out, "2/3", &[]).ok();
    let other = "of another experiment (hash ";
    // Other overrides: the stale shard of an earlier submission with other IMSIM_ARGS.
    refused(&out, other, shard(&file, &out, "2/3", &["--trials", "1600"]));
    refused(&out, other, shard(&file, &out, "2/3", &["--seed", "8"]));
    // The file edited.
    let edited = experiment_file(&dir, "edited.toml", &PLAIN.replace("replications = 3", "replications = 4"));
    refused(&out, other, shard(&edited, &out, "2/3", &[]));
    // Another K/N of the same experiment.
    refused(&out, "holds shard 2/3 of this experiment, not shard 1/3", shard(&file, &out, "1/3", &[]));
    refused(&out, "holds shard 2/3 of this experiment, not shard 2/4", shard(&file, &out, "2/4", &[]));
    // `--force` replaces it.
    shard(&file, &out, "2/3", &["--seed", "8", "--force"]).ok();
    let again = shard(&file, &out, "2/3", &["--seed", "8"]).stdout();
    assert!(again.contains("already finished"), "{again}");

    // Other commands' finished results are refused as before, both ways.
    let whole = dir.join("whole");
    imsim(["experiment", file.to_str().unwrap(), "--out", whole.to_str().unwrap()]).ok();
    refused(&whole, "already holds the results of", shard(&file, &whole, "1/3", &[]));
    refused(
        &out,
        "already holds the results of `imsim experiment --shard`",
        imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()]),
    );
    refused(
        &out,
        "already holds the results of `imsim experiment --shard`",
        imsim(["run", "--trials", "100", "--replications", "1", "--out", out.to_str().unwrap()]),
    );
}

#[test]
fn an_interrupted_shard_run_again_resumes_and_nothing_else_touches_it() {
    let dir = scratch("idempotent-resume");
    let file = experiment_file(&dir, "p.toml", PLAIN);
    let straight = dir.join("straight");
    shard(&file, &straight, "2/2", &["--checkpoint-every", "200"]).ok();

    // Shard 2/2 (replications 1 and 2) stopped inside its run, as a
    // preempted or cancelled Slurm task is.
    let out = dir.join("stopped");
    shard(&file, &out, "2/2", &["--checkpoint-every", "200", "--halt-after", "3000"]).interrupted(130);
    // Another experiment or part is refused, its checkpoint untouched.
    refused(
        &out,
        "holds an interrupted shard 2/2 of another experiment (hash ",
        shard(&file, &out, "2/2", &["--seed", "9"]),
    );
    refused(
        &out,
        "holds an interrupted shard 2/2 of this experiment, not shard 1/2",
        shard(&file, &out, "1/2", &[]),
    );
    refused(
        &out,
        "holds an interrupted run; continue it with `imsim resume",
        imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()]),
    );
    // The same command again (from another spelling of the path) resumes it.
    let dotted = dir.join(".").join("p.toml");
    let again = shard(&dotted, &out, "2/2", &["--checkpoint-every", "200"]).stdout();
    assert!(again.contains("shard 2/2 was interrupted: resuming it"), "{again}");
    assert!(!out.join("checkpoint").exists());
    let csv = |d: &Path| std::fs::read(d.join("replications.csv")).unwrap();
    assert!(csv(&out) == csv(&straight), "the resumed shard's rows are the straight run's");
    assert_eq!(log_digests(&out), log_digests(&straight));
    // And once more: finished.
    let done = shard(&file, &out, "2/2", &[]).stdout();
    assert!(done.contains("already finished"), "{done}");
}
