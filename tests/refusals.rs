//! Reliability, round three (issue 23), the classes fixed so far: one
//! command never overwrites another's finished results without `--force`
//! (every refusal leaves every file as it was), an edited experiment
//! manifest is refused with its checkpoints kept, a bad `IMSIM_ISA` is one
//! line and exit 2, `plot` draws an experiment with variants, `inspect`
//! reads a pipe, and the interruption message names a variant's checkpoints.

use crate::common::{files_under, imsim, imsim_command, scratch, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

/// 2 variants × (tp 2 + random 1 replications): 6 in the whole list.
const VARIANTS: &str = "seed = 3\ntrials = 1000\nreplications = 2\npredictor_lrs = [0.05]\n\
    [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"random\"\nreplications = 1\n\
    [[variants]]\nname = \"a\"\n[[variants]]\nname = \"b\"\nparams = { selector.tau = 0.05 }\n";

/// One cell of 3 replications, no variants.
const PLAIN: &str = "seed = 9\ntrials = 1000\nreplications = 3\n[[cells]]\ncondition = \"tp\"\n";

fn file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// Every file under `dir` with its bytes, but the lock (it holds a pid).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    if !dir.exists() {
        return Vec::new();
    }
    files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().is_none_or(|n| n != imsim::outdir::lock::LOCK_FILE))
        .map(|p| (p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()))
        .collect()
}

/// `o` is a one-line refusal (exit 2) saying `what`.
fn refused(o: &Output, what: &str, case: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{case}: {e}");
    assert_eq!(e.lines().count(), 1, "{case}: one line: {e}");
    assert!(e.contains(what), "{case}: expected {what:?} in {e}");
}

fn run(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", "--replications", "2", "--trials", "400", "--threads", "1", "--out", s(out)];
    args.extend(extra);
    imsim(&args)
}

fn experiment(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["experiment", s(spec), "--out", s(out), "--group-size", "2", "--threads", "1"];
    args.extend(extra);
    imsim(&args)
}

/// `spec`'s two halves, `--shard 1/2` and `2/2`, in `dir/part-1`, `dir/part-2`.
fn halves(spec: &Path, dir: &Path) -> Vec<PathBuf> {
    (1..=2)
        .map(|k| {
            let out = dir.join(format!("part-{k}"));
            ok(experiment(spec, &out, &["--shard", &format!("{k}/2")]));
            out
        })
        .collect()
}

/// `imsim merge` of `parts` into `out`, with `extra` options.
fn merge(parts: &[PathBuf], out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(|p| s(p)));
    args.extend(["--out", s(out)]);
    args.extend(extra);
    imsim(&args)
}

#[test]
fn no_command_overwrites_another_commands_finished_results() {
    let dir = scratch("issue-23-cross");
    let plain = file(&dir, "plain.toml", PLAIN);
    let variants = file(&dir, "variants.toml", VARIANTS);
    let run_dir = dir.join("run");
    ok(run(&run_dir, &[]));
    let exp_dir = dir.join("experiment");
    ok(experiment(&plain, &exp_dir, &[]));
    let var_dir = dir.join("variants");
    ok(experiment(&variants, &var_dir, &[]));
    let parts = halves(&plain, &dir);
    let merge = |out: &Path| merge(&parts, out, &[]);
    let of_run = "already holds the results of `imsim run` (results.json)";
    let of_experiment = "already holds the results of `imsim experiment` or `imsim merge` (cells.csv)";
    let of_variants = "already holds the results of `imsim experiment` (with variants) (variants.csv)";
    let of_shard = "already holds the results of `imsim experiment --shard` (shard.json)";
    type Command<'a> = Box<dyn Fn() -> Output + 'a>;
    let cases: Vec<(&str, &Path, Command, &str)> = vec![
        ("merge into a run", &run_dir, Box::new(|| merge(&run_dir)), of_run),
        ("merge into an experiment", &exp_dir, Box::new(|| merge(&exp_dir)), of_experiment),
        ("merge into variants", &var_dir, Box::new(|| merge(&var_dir)), of_variants),
        (
            "a shard into an experiment",
            &exp_dir,
            Box::new(|| experiment(&plain, &exp_dir, &["--shard", "1/3"])),
            of_experiment,
        ),
        ("an experiment into a run", &run_dir, Box::new(|| experiment(&plain, &run_dir, &[])), of_run),
        ("a run into an experiment", &exp_dir, Box::new(|| run(&exp_dir, &[])), of_experiment),
        ("a run into a shard", &parts[0], Box::new(|| run(&parts[0], &[])), of_shard),
        (
            "another experiment into variants",
            &var_dir,
            Box::new(|| experiment(&plain, &var_dir, &[])),
            of_variants,
        ),
    ];
    for (case, target, command, what) in &cases {
        let before = snapshot(target);
        let o = command();
        refused(&o, what, case);
        assert!(stderr(&o).contains("pass --force"), "{case}: {}", stderr(&o));
        assert!(snapshot(target) == before, "{case}: a refusal changed {}", target.display());
    }
    // A resume of a finished directory says what it holds.
    for (target, what) in [(&run_dir, "`imsim run`"), (&parts[0], "`imsim experiment --shard`")] {
        let o = imsim(&["resume", s(target)]);
        refused(
            &o,
            &format!("it holds the finished results of {what}: there is nothing to resume"),
            "resume",
        );
    }
}

#[test]
fn an_edited_experiment_manifest_is_refused_and_its_checkpoints_kept() {
    let dir = scratch("issue-23-shard-manifest");
    let spec = file(&dir, "variants.toml", VARIANTS);
    let out = dir.join("shard-2-of-3");
    let halted = experiment(&spec, &out, &["--shard", "2/3", "--halt-after", "300"]);
    assert_eq!(halted.status.code(), Some(130), "{}", stderr(&halted));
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
        let o = imsim(&["resume", s(&out)]);
        refused(&o, expect, &shard.to_string());
        std::fs::write(&manifest, &original).unwrap();
        assert!(snapshot(&out) == before, "{shard}: a refused resume changed the shard");
    }
    let resumed = imsim(&["resume", s(&out)]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let done: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("shard.json")).unwrap()).unwrap();
    assert_eq!(done["finished"], true);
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
        let o = imsim_command()
            .env("IMSIM_ISA", value)
            .args(["run", "--replications", "1", "--trials", "10", "--out", s(&out)])
            .output()
            .unwrap();
        refused(&o, expect, value);
        let e = stderr(&o);
        assert!(e.contains(accepted), "{value}: {e}");
        assert!(!out.exists(), "{value}: nothing was written");
    }
}

#[test]
fn plot_draws_an_experiment_with_variants_and_inspect_reads_a_pipe() {
    let dir = scratch("issue-23-plot");
    let spec = file(&dir, "variants.toml", VARIANTS);
    let out = dir.join("out");
    ok(experiment(&spec, &out, &[]));
    let figures = ["fig-variants.png", "a/fig3.png", "b/fig3.png", "a/fig4-5-tp.png"];
    let drawn: Vec<Vec<u8>> = figures.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    for f in figures {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    let csv = std::fs::read(out.join("variants.csv")).unwrap();
    ok(imsim(&["plot", s(&out)]));
    for (f, bytes) in figures.iter().zip(&drawn) {
        assert!(std::fs::read(out.join(f)).unwrap() == *bytes, "{f} redrawn byte for byte");
    }
    assert_eq!(std::fs::read(out.join("variants.csv")).unwrap(), csv, "plot only draws");
    let log = out.join("a/logs/tp/lr-0.05/rep-0.mcap");
    let direct = ok(imsim(&["inspect", s(&log)]));
    let piped = ok(imsim_command()
        .args(["inspect", "/dev/stdin"])
        .stdin(std::fs::File::open(&log).unwrap())
        .output()
        .unwrap());
    let body = |o: &Output| String::from_utf8_lossy(&o.stdout).lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&piped), body(&direct), "the same log through a pipe");
}

/// Relative paths of every file under `dir` (not the lock).
fn listing(dir: &Path) -> Vec<PathBuf> {
    snapshot(dir).into_iter().map(|(p, _)| p).collect()
}

#[test]
fn force_leaves_exactly_what_the_new_command_writes() {
    let dir = scratch("issue-23-force");
    let plain = file(&dir, "plain.toml", PLAIN);
    let variants = file(&dir, "variants.toml", VARIANTS);
    let fresh = dir.join("fresh");
    ok(experiment(&plain, &fresh, &[]));
    let parts = halves(&plain, &dir);
    for (case, over) in [("experiment", true), ("merge", false)] {
        let out = dir.join(format!("over-{case}"));
        ok(experiment(&variants, &out, &[]));
        std::fs::write(out.join("notes.txt"), "mine\n").unwrap();
        // A folder of the user's that holds a `logs/` is not a variant's.
        std::fs::create_dir_all(out.join("mine/logs")).unwrap();
        std::fs::write(out.join("mine/plan.txt"), "mine too\n").unwrap();
        std::fs::write(out.join("mine/logs/keep.txt"), "and this\n").unwrap();
        let o = if over {
            ok(experiment(&plain, &out, &["--force"]))
        } else {
            ok(merge(&parts, &out, &["--force"]))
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
fn merge_checks_what_it_merges_and_a_refusal_changes_nothing() {
    let dir = scratch("issue-23-merge");
    let plain = file(&dir, "plain.toml", PLAIN);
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
    ok(experiment(&plain, &existing, &[]));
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
            let o = merge(&shards, &target, if force { &["--force"] } else { &[] });
            refused(&o, named, case);
            assert!(
                stderr(&o).contains(s(&shards[*which])),
                "{case}: names the shard's file: {}",
                stderr(&o)
            );
            if force {
                assert!(snapshot(&target) == before, "{case}: the finished experiment is as it was");
            } else {
                assert!(listing(&target).is_empty(), "{case}: nothing written: {:?}", listing(&target));
            }
        }
    }
}

/// Rewrites the imsim log `good` into `bad` with every message stamped `at`.
fn restamped(good: &Path, bad: &Path, at: u64) {
    let bytes = std::fs::read(good).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(bad).unwrap());
    let mut w = mcap::WriteOptions::new().library("imsim/restamped").create(file).unwrap();
    for index in &summary.metadata_indexes {
        w.write_metadata(&mcap::read::metadata(&bytes, index).unwrap()).unwrap();
    }
    let mut ids = std::collections::BTreeMap::new();
    for (id, c) in &summary.channels {
        let s = c.schema.as_ref().unwrap();
        let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
        ids.insert(*id, w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata).unwrap());
    }
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: ids[&m.channel.id],
            sequence: m.sequence,
            log_time: at,
            publish_time: at,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_log_stamped_before_imsims_epoch_is_refused() {
    let dir = scratch("issue-23-epoch");
    let out = dir.join("run");
    ok(run(&out, &[]));
    let good = out.join("logs/tp/lr-0.05/rep-0.mcap");
    let zero = dir.join("zero.mcap");
    restamped(&good, &zero, 0);
    let o = imsim(&["inspect", s(&zero)]);
    refused(&o, "stamped 0 ns, before imsim's epoch", "all times 0");
    // The same rewrite at imsim's own first time still reads.
    let at_epoch = dir.join("epoch.mcap");
    restamped(&good, &at_epoch, imsim::log::EPOCH_NS);
    assert_eq!(
        imsim::log::read_log(&at_epoch).unwrap().messages,
        imsim::log::read_log(&good).unwrap().messages
    );
}
