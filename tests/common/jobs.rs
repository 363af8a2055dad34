//! Small jobs that several modules make, to stop, refuse, damage or
//! overwrite: a quick run, a run of two groups, an experiment in pairs and
//! its two halves, and what a directory holds before and after.

use super::{Imsim, every_file, imsim};
use std::path::{Path, PathBuf};

/// 2 variants × (tp 2 + random 1 replications): 6 in the whole list.
pub const TWO_VARIANTS: &str = "seed = 3\ntrials = 1000\nreplications = 2\npredictor_lrs = [0.05]\n\
    [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"random\"\nreplications = 1\n\
    [[variants]]\nname = \"a\"\n[[variants]]\nname = \"b\"\nparams = { selector.tau = 0.05 }\n";

/// One cell of 3 replications, no variants.
pub const ONE_CELL: &str = "seed = 9\ntrials = 1000\nreplications = 3\n[[cells]]\ncondition = \"tp\"\n";

/// Two groups of two `tp` replications of 600 trials, checkpoints every 100 (`--out` to follow).
pub const SMALL_RUN: &str = "run --replications 4 --trials 600 --group-size 2 --checkpoint-every 100";

/// [`SMALL_RUN`] into `out` with `--force`, `extra` after.
pub fn small_run(out: &Path, extra: &[&str]) -> Imsim {
    imsim(SMALL_RUN.split(' ')).args(["--force", "--out", out.to_str().unwrap()]).args(extra)
}

/// `imsim run` of 2 `tp` replications of 400 trials on one thread into `out`.
pub fn quick_run(out: &Path, extra: &[&str]) -> Imsim {
    imsim(["run", "--replications", "2", "--trials", "400", "--threads", "1"])
        .args(["--out", out.to_str().unwrap()])
        .args(extra)
}

/// `imsim experiment SPEC` in groups of 2 on one thread into `out`.
pub fn paired_experiment(spec: &Path, out: &Path, extra: &[&str]) -> Imsim {
    imsim(["experiment", spec.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--group-size", "2", "--threads", "1"])
        .args(extra)
}

/// `spec`'s two halves, `--shard 1/2` and `2/2`, in `dir/part-1`, `dir/part-2`.
pub fn halves(spec: &Path, dir: &Path) -> Vec<PathBuf> {
    (1..=2)
        .map(|k| {
            let out = dir.join(format!("part-{k}"));
            paired_experiment(spec, &out, &["--shard", &format!("{k}/2")]).ok();
            out
        })
        .collect()
}

/// Every file under `dir` with its bytes, but the lock; none if there is no `dir`.
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    if dir.exists() { every_file(dir) } else { Vec::new() }
}

/// Relative paths of every file under `dir` (not the lock).
pub fn listing(dir: &Path) -> Vec<PathBuf> {
    snapshot(dir).into_iter().map(|(p, _)| p).collect()
}
