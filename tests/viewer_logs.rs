//! Issue 13, "Replay in a real viewer": every log a run writes (a new run at
//! every level, an interrupted run, a resumed one) has chunk indexes a viewer
//! can take the recording's start from, and `inspect` refuses one that has not.
//! The browser test itself is `tests/viewer/run.sh` (run by `.ci/run`).

use crate::common::{Imsim, files_under, imsim, rewrite_log, scratch};
use imsim::log::mcap_chunks::mcap_chunk_problem;
use imsim::log::sim_time;
use mcap::records::ChunkIndex;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every `.mcap` file under `dir`, sorted.
fn logs_under(dir: &Path) -> Vec<PathBuf> {
    let mut files = files_under(dir);
    files.retain(|p| p.extension().is_some_and(|e| e == "mcap"));
    files
}

/// What Lichtblick needs of a log: every chunk index has messages, and the
/// smallest chunk start is the Statistics start, the run-start event at
/// simulated time 0. `imsim inspect` agrees.
fn assert_viewer_ready(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    let stats = summary.stats.expect("a Statistics record");
    let chunks = &summary.chunk_indexes;
    assert!(!chunks.is_empty(), "{}: no chunk", path.display());
    assert_eq!(stats.chunk_count as usize, chunks.len());
    for (i, c) in chunks.iter().enumerate() {
        assert!(!c.message_index_offsets.is_empty(), "{}: chunk {i} holds no message: {c:?}", path.display());
        assert!(c.message_start_time <= c.message_end_time, "{}: chunk {i}", path.display());
    }
    let start = chunks.iter().map(|c| c.message_start_time).min().unwrap();
    let end = chunks.iter().map(|c| c.message_end_time).max().unwrap();
    assert_eq!(start, stats.message_start_time, "{}: chunk start vs Statistics", path.display());
    assert_eq!(end, stats.message_end_time, "{}: chunk end vs Statistics", path.display());
    assert_eq!(start, sim_time(0), "{}: the run-start event opens the log", path.display());
    imsim(["inspect", path.to_str().unwrap()]).ok();
}

/// 2 `tp` replications of 3,000 trials in groups of 1, logged at `level`
/// (every 200th trial at `steps`), a checkpoint every 500, into `out`.
fn run(out: &Path, level: &str, extra: &[&str]) -> Imsim {
    imsim("run --condition tp --replications 2 --group-size 1 --trials 3000 --log".split(' '))
        .args([
            level,
            "--log-every",
            "200",
            "--checkpoint-every",
            "500",
            "--force",
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
}

#[test]
fn issue_13_every_chunk_holds_messages_at_every_level_interrupted_and_resumed() {
    let dir = scratch("issue-13-levels");
    for level in ["summary", "trials", "steps"] {
        let out = dir.join(level);
        run(&out, level, &[]).ok();
        let logs = logs_under(&out);
        assert_eq!(logs.len(), 2, "{level}");
        logs.iter().for_each(|p| assert_viewer_ready(p));
    }
    // Interrupted at the first move and between checkpoints: the closed logs,
    // then the logs `resume` rebuilds from the checkpoints and finishes. The
    // interruption stops every group, so a group that had not started yet
    // (the second worker was slower to begin) has no log until the resume.
    for halt in ["1", "17000"] {
        let out = dir.join(format!("halted-{halt}"));
        run(&out, "steps", &["--halt-after", halt]).interrupted(130);
        let logs = logs_under(&out);
        assert!(!logs.is_empty() && logs.len() <= 2, "{logs:?}");
        logs.iter().for_each(|p| assert_viewer_ready(p));
        imsim(["resume", out.to_str().unwrap()]).ok();
        let all = logs_under(&out);
        assert_eq!(all.len(), 2);
        assert!(logs.iter().all(|p| all.contains(p)), "the halted run's logs are kept");
        all.iter().for_each(|p| assert_viewer_ready(p));
    }
}

/// Rewrites the imsim log `good` as imsim did before issue 13: schemas and
/// channels, then the metadata record (which ends the chunk they opened, with
/// no message in it), then the messages.
fn with_empty_first_chunk(good: &Path, bad: &Path) {
    rewrite_log(good, bad, "imsim/before-issue-13", false, |m| (m.log_time, m.publish_time));
}

#[test]
fn issue_13_inspect_reports_a_log_whose_chunks_start_before_its_first_message() {
    let dir = scratch("issue-13-inspect");
    let out = dir.join("run");
    run(&out, "summary", &[]).ok();
    let good = out.join("logs/tp/lr-0.05/rep-0.mcap");
    let bad = dir.join("empty-chunk.mcap");
    with_empty_first_chunk(&good, &bad);
    // The MCAP readers take it, and so does read_log: it is the viewers that fail.
    assert_eq!(imsim::log::read_log(&bad).unwrap().digest, imsim::log::read_log(&good).unwrap().digest);
    let chunks = mcap::Summary::read(&std::fs::read(&bad).unwrap()).unwrap().unwrap().chunk_indexes;
    assert_eq!(chunks[0].message_start_time, 0, "the rewrite has the old empty chunk");

    let err = imsim(["inspect", bad.to_str().unwrap()]).refused(2, "empty-chunk.mcap");
    assert!(err.contains("chunk 0 of") && err.contains("holds no message") && err.contains("1970"), "{err}");

    // A chunk with messages whose index starts before the first message.
    let first = sim_time(0);
    let chunk = |start: u64| ChunkIndex {
        message_start_time: start,
        message_end_time: first + 10,
        chunk_start_offset: 8,
        chunk_length: 100,
        message_index_offsets: BTreeMap::from([(1, 200)]),
        message_index_length: 30,
        compression: "zstd".to_string(),
        compressed_size: 50,
        uncompressed_size: 90,
    };
    assert_eq!(mcap_chunk_problem(&[chunk(first), chunk(first + 5)], Some(first)), None);
    let why = mcap_chunk_problem(&[chunk(first), chunk(first - 1)], Some(first)).unwrap();
    assert!(why.starts_with("MCAP chunk 1 of 2") && why.contains("before the first message"), "{why}");
}
