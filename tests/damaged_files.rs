//! Damaged, tampered or foreign files a command is given (issues 14 and
//! 23): a log with any one byte flipped, or stamped before imsim's epoch,
//! is refused naming it; a tampered checkpoint manifest (the corpus
//! `tests/bad-inputs/manifests/`, one tampering a file), another run's
//! manifest or an edited experiment (shard) manifest is refused and the
//! checkpoints stay usable; `resume` refuses a finished replication's lost
//! log and rebuilds one that lost only its summary; `merge` refuses a
//! damaged shard, writing nothing, naming the shard's file. Every refusal
//! is one line, exit 2.

use crate::common::{
    ONE_CELL, TWO_VARIANTS, column, experiment_file, halves, imsim, listing, merge, paired_experiment,
    quick_run, results, rewrite_log, scratch, small_run, snapshot, stderr,
};
use imsim::log::read_log;
use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_single_byte_corruption_of_a_log_is_refused() {
    let dir = scratch("rel-crc");
    imsim(["run", "--replications", "1", "--trials", "300", "--out", dir.to_str().unwrap()]).ok();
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
            imsim([command, bad.to_str().unwrap()]).refused(2, "bad.mcap");
        }
    }
}

/// Rewrites the imsim log `good` into `bad` with every message stamped `at`.
fn restamped(good: &Path, bad: &Path, at: u64) {
    rewrite_log(good, bad, "imsim/restamped", true, |_| (at, at));
}

#[test]
fn a_log_stamped_before_imsims_epoch_is_refused() {
    let dir = scratch("issue-23-epoch");
    let out = dir.join("run");
    quick_run(&out, &[]).ok();
    let good = out.join("logs/tp/lr-0.05/rep-0.mcap");
    let zero = dir.join("zero.mcap");
    restamped(&good, &zero, 0);
    imsim(["inspect", s(&zero)]).refused(2, "stamped 0 ns, before imsim's epoch");
    // The same rewrite at imsim's own first time still reads.
    let at_epoch = dir.join("epoch.mcap");
    restamped(&good, &at_epoch, imsim::log::EPOCH_NS);
    assert_eq!(
        imsim::log::read_log(&at_epoch).unwrap().messages,
        imsim::log::read_log(&good).unwrap().messages
    );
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
    small_run(&reference, &[]).ok();
    let expected = results(&reference);
    let out = dir.join("interrupted");
    small_run(&out, &["--halt-after", "800", "--threads", "2"]).interrupted(130);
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
        imsim(["resume", out.to_str().unwrap()]).refused(2, expect);
        assert!(out.join("checkpoint/group-00000.ckpt").exists(), "{pointer}: the checkpoints are kept");
        assert!(!out.join("results.json").exists(), "{pointer}: nothing was written");
    }
    // Another run's (valid) manifest does not belong to these checkpoints.
    let other = dir.join("other");
    let args = ["--halt-after", "300", "--threads", "1", "--seed", "2"];
    small_run(&other, &args).interrupted(130);
    std::fs::copy(other.join("checkpoint/manifest.json"), &manifest).unwrap();
    imsim(["resume", out.to_str().unwrap()]).refused(2, "belongs to another job");
    std::fs::write(&manifest, &original).unwrap();
    imsim(["resume", out.to_str().unwrap()]).ok();
    assert_eq!(results(&out), expected, "the untouched checkpoints finish the run");
}

#[test]
fn an_edited_experiment_manifest_is_refused_and_its_checkpoints_kept() {
    let dir = scratch("issue-23-shard-manifest");
    let spec = experiment_file(&dir, "variants.toml", TWO_VARIANTS);
    let out = dir.join("shard-2-of-3");
    let halted = paired_experiment(&spec, &out, &["--shard", "2/3", "--halt-after", "300"]).interrupted(130);
    // Shard 2/3 is replications 2..4: variant a's last and variant b's first.
    // The message names the variant's checkpoint directory.
    assert!(
        stderr(&halted).contains(&format!("{}", out.join("a").join("checkpoint").display())),
        "{}",
        stderr(&halted)
    );
    let manifest = out.join("checkpoint/manifest.json");
    let original = std::fs::read_to_string(&manifest).unwrap();
    let before = snapshot(&out);
    let cases = [
        (serde_json::json!({"k": 1, "n": 0}), "shard must be K/N with 1 <= K <= N, got 1/0"),
        (serde_json::json!({"k": 0, "n": 3}), "shard must be K/N with 1 <= K <= N, got 0/3"),
        (serde_json::json!({"k": 4, "n": 3}), "shard must be K/N with 1 <= K <= N, got 4/3"),
        (serde_json::json!({"k": 3, "n": 3}), "belongs to another job"),
        (serde_json::json!({"k": 1, "n": 100}), "belongs to another job"),
    ];
    for (shard, expect) in cases {
        let mut json: serde_json::Value = serde_json::from_str(&original).unwrap();
        json["job"]["shard"] = shard.clone();
        std::fs::write(&manifest, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
        imsim(["resume", s(&out)]).refused(2, expect);
        std::fs::write(&manifest, &original).unwrap();
        assert!(snapshot(&out) == before, "{shard}: a refused resume changed the shard");
    }
    imsim(["resume", s(&out)]).ok();
    let done: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("shard.json")).unwrap()).unwrap();
    assert_eq!(done["finished"], true);
}

#[test]
fn resume_checks_the_logs_of_finished_worlds_and_rebuilds_or_refuses() {
    let dir = scratch("rel-finished-logs");
    let reference = dir.join("reference");
    let run = |out: &Path, extra: &[&str]| {
        // Seed 4: group 0's longest replication makes 4,510 moves, group 1's 6,372.
        let mut args = vec!["--log", "trials", "--threads", "1", "--seed", "4"];
        args.extend(extra);
        small_run(out, &args)
    };
    run(&reference, &[]).ok();
    let expected = results(&reference);
    // Group 0 (replications 0, 1) makes about as many moves as its longer
    // replication; on one thread, stopping each group 50 moves later
    // leaves group 0 finished and group 1 under way.
    let moves: Vec<u64> = column(&expected.0, "moves").iter().map(|v| v.parse().unwrap()).collect();
    let (group0, group1) = (moves[0].max(moves[1]), moves[2].max(moves[3]));
    assert!(group0 + 100 < group1, "group 1 must outlast group 0 ({group0}, {group1})");
    let halt = (group0 + 50).to_string();
    let finished = |name: &str| {
        let out = dir.join(name);
        run(&out, &["--halt-after", &halt]).interrupted(130);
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
        imsim(["resume", out.to_str().unwrap()])
            .refused(2, "rep-1.mcap, the log of a replication that had finished");
        assert!(
            out.join("checkpoint").exists() && !out.join("results.json").exists(),
            "{name}: nothing lost"
        );
        std::fs::write(&log, &bytes).unwrap();
        imsim(["resume", out.to_str().unwrap()]).ok();
        assert_eq!(results(&out), expected, "{name}");
    }
    // Only the summary lost (the file cut at its data end): rebuilt from the messages.
    let (out, log) = finished("no-summary");
    let bytes = std::fs::read(&log).unwrap();
    let summary = imsim_mcap_summary_start(&bytes);
    std::fs::write(&log, &bytes[..summary]).unwrap();
    assert!(read_log(&log).is_err());
    imsim(["resume", out.to_str().unwrap()]).ok();
    assert_eq!(results(&out), expected, "the rebuilt log holds the same messages");
}

/// Where an MCAP file's summary section starts (from its footer).
fn imsim_mcap_summary_start(bytes: &[u8]) -> usize {
    // Footer: opcode, length, summary_start (u64), summary_offset_start, crc; then the magic.
    let footer = bytes.len() - 8 - (1 + 8 + 8 + 8 + 4);
    u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize
}

#[test]
fn merge_checks_what_it_merges_and_a_refusal_changes_nothing() {
    let dir = scratch("issue-23-merge");
    let plain = experiment_file(&dir, "plain.toml", ONE_CELL);
    let good = halves(&plain, &dir);
    let log = PathBuf::from("logs/tp/lr-0.05/rep-0.mcap");
    let bytes = std::fs::read(good[0].join(&log)).unwrap();
    let rows = std::fs::read_to_string(good[1].join("replications.csv")).unwrap();
    type Damage = Box<dyn Fn(&Path)>;
    let cut = bytes[..bytes.len() / 2].to_vec();
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 3] ^= 0x10;
    let cut_row = rows[..rows.len() - 9].to_string();
    let cases: Vec<(&str, usize, Damage, &str)> = vec![
        (
            "a log cut in half",
            0,
            Box::new(move |d| std::fs::write(d.join("logs/tp/lr-0.05/rep-0.mcap"), &cut).unwrap()),
            "rep-0.mcap",
        ),
        (
            "an emptied log",
            0,
            Box::new(|d| std::fs::write(d.join("logs/tp/lr-0.05/rep-0.mcap"), b"").unwrap()),
            "rep-0.mcap",
        ),
        (
            "a flipped byte",
            0,
            Box::new(move |d| std::fs::write(d.join("logs/tp/lr-0.05/rep-0.mcap"), &flipped).unwrap()),
            "rep-0.mcap",
        ),
        (
            "a row cut short",
            1,
            Box::new(move |d| std::fs::write(d.join("replications.csv"), &cut_row).unwrap()),
            "replications.csv",
        ),
    ];
    let existing = dir.join("existing");
    paired_experiment(&plain, &existing, &[]).ok();
    for (case, which, damage, named) in &cases {
        let shards: Vec<PathBuf> = good
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let copy = dir.join(format!("copy-{i}"));
                let _ = std::fs::remove_dir_all(&copy);
                assert!(
                    std::process::Command::new("cp").args(["-a", s(g), s(&copy)]).status().unwrap().success()
                );
                copy
            })
            .collect();
        damage(&shards[*which]);
        for (target, force) in [(dir.join("new"), false), (existing.clone(), true)] {
            let before = snapshot(&target);
            let err =
                merge(&shards, &target).args(if force { &["--force"][..] } else { &[] }).refused(2, named);
            assert!(err.contains(s(&shards[*which])), "{case}: names the shard's file: {err}");
            if force {
                assert!(snapshot(&target) == before, "{case}: the finished experiment is as it was");
            } else {
                assert!(listing(&target).is_empty(), "{case}: nothing written: {:?}", listing(&target));
            }
        }
    }
}
