//! On a cluster (issue 15): `imsim experiment --shard K/N` and `imsim merge`
//! give, byte for byte, the directory one machine's `imsim experiment`
//! writes; merge refuses shards that do not make one experiment, writing
//! nothing; an interrupted shard resumes. (`.ci/cluster/slurm.sh` runs the
//! same through a real Slurm job array.)

use crate::common::{
    Imsim, assert_same_files, every_file, experiment_file, imsim, log_digests, merge, scratch, stderr,
};
use std::path::{Path, PathBuf};

/// 2 variants × (tp 2 + random 2 replications): 8 in the whole list.
const VARIANTS: &str = "seed = 5\ntrials = 1200\nreplications = 2\npredictor_lrs = [0.05]\n\
    [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"random\"\n\
    [[variants]]\nname = \"a\"\n[[variants]]\nname = \"b\"\nparams = { selector.tau = 0.05 }\n";

/// One cell of 3 replications, no variants.
const PLAIN: &str =
    "seed = 7\ntrials = 1500\nreplications = 3\n[[cells]]\ncondition = \"sp\"\npredictor_lrs = [0.02]\n";

/// `imsim experiment FILE --out OUT` in groups of 2 on one thread, `extra` after.
fn experiment(file: &Path, out: &Path, extra: &[&str]) -> Imsim {
    imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--group-size", "2", "--threads", "1"])
        .args(extra)
}

fn shards(file: &Path, dir: &Path, n: u32) -> Vec<PathBuf> {
    (1..=n)
        .map(|k| {
            let out = dir.join(format!("shard-{k}-of-{n}"));
            experiment(file, &out, &["--shard", &format!("{k}/{n}")]).ok();
            out
        })
        .collect()
}

fn names(files: &[(PathBuf, Vec<u8>)]) -> Vec<String> {
    files.iter().map(|(p, _)| p.display().to_string()).collect()
}

#[test]
fn shards_merge_into_the_one_machine_experiment_byte_for_byte() {
    let dir = scratch("cluster-merge");
    let file = experiment_file(&dir, "v.toml", VARIANTS);
    let whole = dir.join("whole");
    experiment(&file, &whole, &[]).ok();
    let expected = every_file(&whole);
    assert!(
        names(&expected).contains(&"b/logs/random/lr-0/rep-1.mcap".to_string()),
        "{:?}",
        names(&expected)
    );
    assert!(names(&expected).contains(&"fig-variants.png".to_string()));

    // 3 parts: 0..2, 2..5 (across the variants), 5..8.
    let parts = shards(&file, &dir.join("by-3"), 3);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(parts[1].join("shard.json")).unwrap()).unwrap();
    assert_eq!(manifest["replications"], serde_json::json!({ "start": 2, "end": 5 }));
    assert_eq!((manifest["total"].as_u64(), manifest["finished"].as_bool()), (Some(8), Some(true)));
    assert!(!parts[1].join("a/cells.csv").exists() && !parts[1].join("fig3.png").exists(), "no summary");
    assert!(parts[1].join("a/logs/random/lr-0/rep-1.mcap").exists());
    assert!(!parts[1].join("a/logs/tp").exists(), "only the shard's own logs");
    // Given in any order.
    let merged = dir.join("merged");
    let said = merge(&[parts[2].clone(), parts[0].clone(), parts[1].clone()], &merged).stdout();
    assert!(said.contains("(logs: 8 hard-linked, 0 copied)"), "{said}");
    assert_same_files(&whole, &merged, "merged from 3 parts");

    // One part, and 9 parts of 8 (the first empty): the same bytes.
    for n in [1, 9] {
        let parts = shards(&file, &dir.join(format!("by-{n}")), n);
        let out = dir.join(format!("merged-{n}"));
        merge(&parts, &out).ok();
        assert_same_files(&whole, &out, &format!("merged from {n} parts"));
    }
}

/// A refused merge: exit code 2, one line containing `expected`, nothing written.
fn refused(shards: &[PathBuf], out: &Path, expected: &str) {
    let before = out.exists().then(|| every_file(out));
    merge(shards, out).refused(2, expected);
    assert!(
        out.exists().then(|| every_file(out)) == before,
        "a refused merge writes nothing ({})",
        out.display()
    );
}

#[test]
fn merge_refuses_shards_that_are_not_one_whole_experiment() {
    let dir = scratch("cluster-refusals");
    let file = experiment_file(&dir, "p.toml", PLAIN);
    let parts = shards(&file, &dir.join("parts"), 3);
    let out = dir.join("out");
    let (p1, p2, p3) = (parts[0].clone(), parts[1].clone(), parts[2].clone());

    refused(&[p1.clone(), p3.clone()], &out, "replications 1..2 of 3 (from sp η_p=0.02 #1) are missing");
    refused(&[p1.clone(), p2.clone()], &out, "replications 2..3 of 3 (from sp η_p=0.02 #2) are missing");
    refused(&[p1.clone(), p2.clone(), p2.clone(), p3.clone()], &out, "replications 1..2 of 3");
    refused(&[p1.clone(), p2.clone(), p2.clone(), p3.clone()], &out, "are in both shard 2/3");
    // A shard of the same file under another seed is another experiment.
    let other = dir.join("other");
    experiment(&file, &other, &["--shard", "2/3", "--seed", "8"]).ok();
    refused(&[p1.clone(), other.clone(), p3.clone()], &out, "is a shard of another experiment");
    // Not shards: an empty directory, a finished experiment, merge's own output.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    refused(&[empty], &out, "is not a shard directory (no shard.json)");
    let merged = dir.join("merged");
    merge(&parts, &merged).ok();
    refused(
        std::slice::from_ref(&merged),
        &out,
        "holds the finished results of `imsim experiment` or `imsim merge`, not a shard",
    );
    refused(&[p1.clone(), p2.clone()], &p3, "is a shard directory: give the merged experiment another");
    // Another imsim version.
    let manifest = p2.join("shard.json");
    let good = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, good.replace(env!("CARGO_PKG_VERSION"), "0.0.1")).unwrap();
    refused(&parts, &out, "was run by imsim 0.0.1");
    std::fs::write(&manifest, &good).unwrap();
    // A shard missing a log.
    let log = p2.join("logs/sp/lr-0.02/rep-1.mcap");
    std::fs::rename(&log, log.with_extension("moved")).unwrap();
    refused(&parts, &out, "rep-1.mcap: missing (no such file) (shard 2/3");
    std::fs::rename(log.with_extension("moved"), &log).unwrap();
    // The merged directory is finished: merging into it again needs --force.
    refused(
        &parts,
        &merged,
        "already holds the results of `imsim experiment` or `imsim merge` (cells.csv); pass --force",
    );
}

#[test]
fn an_interrupted_shard_resumes_and_merges_to_the_same_results() {
    let dir = scratch("cluster-resume");
    let file = experiment_file(&dir, "p.toml", PLAIN);
    let whole = dir.join("whole");
    experiment(&file, &whole, &[]).ok();
    let parts = shards(&file, &dir.join("parts"), 2);
    // Shard 2/2 (replications 1 and 2) stopped inside its run, as a
    // preempted Slurm task is.
    let stopped = dir.join("stopped");
    let halt =
        experiment(&file, &stopped, &["--shard", "2/2", "--checkpoint-every", "200", "--halt-after", "3000"])
            .interrupted(130);
    let err = stderr(&halt);
    assert!(err.contains(&format!("imsim resume {}", stopped.display())), "{err}");
    let out = dir.join("out");
    refused(&[parts[0].clone(), stopped.clone()], &out, "unfinished: shard 2/2");
    // (The same command again would resume it too: shard_rerun.rs.)
    imsim(["resume", stopped.to_str().unwrap()]).ok();
    merge(&[parts[0].clone(), stopped], &out).ok();
    for f in ["replications.csv", "cells.csv", "experiment.json", "fig3.png", "fig4-5-sp.png"] {
        assert!(std::fs::read(out.join(f)).unwrap() == std::fs::read(whole.join(f)).unwrap(), "{f}");
    }
    assert_eq!(log_digests(&out), log_digests(&whole));
}
