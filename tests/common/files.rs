//! The files of a test: an experiment file written, every file under a
//! directory with its bytes, compared whole, and a log rewritten otherwise.

use std::path::{Path, PathBuf};

/// Writes the experiment file `dir/name` holding `text`; its path.
pub fn experiment_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
}

/// Every file under `dir` (recursively), sorted by path.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Every file under `dir` but imsim's lock (which holds the pid of its
/// last holder, not a result), by path relative to `dir`, with its bytes,
/// sorted by path.
pub fn every_file(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().is_none_or(|n| n != imsim::outdir::layout::LOCK_FILE))
        .map(|p| (p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()))
        .collect()
}

/// Asserts that `got` holds the files of `want` (as [`every_file`] gives
/// them), with the same bytes, naming the first that differs, where, and
/// how it was made (`how`, e.g. "with --live").
pub fn assert_same_bytes(want: &[(PathBuf, Vec<u8>)], got: &[(PathBuf, Vec<u8>)], how: &str) {
    let names = |l: &[(PathBuf, Vec<u8>)]| l.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(got), names(want), "{how}: the same files");
    for ((path, bytes), (_, reference)) in got.iter().zip(want) {
        let first = bytes.iter().zip(reference).position(|(a, b)| a != b);
        assert!(
            bytes == reference,
            "{} differs {how} ({} bytes, the reference {}; first difference at byte {first:?})",
            path.display(),
            bytes.len(),
            reference.len()
        );
    }
}

/// Asserts that the directory `got` holds the files of `reference` (the
/// lock aside) with the same bytes ([`assert_same_bytes`]).
pub fn assert_same_files(reference: &Path, got: &Path, how: &str) {
    assert_same_bytes(&every_file(reference), &every_file(got), how);
}

/// The values of the column `name` of the CSV `csv`, row by row (after its header).
pub fn column<'a>(csv: &'a str, name: &str) -> Vec<&'a str> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let at = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {header:?}"));
    lines.map(|l| l.split(',').nth(at).unwrap_or_else(|| panic!("row {l:?} has no {name}"))).collect()
}

/// Every log under `dir/logs`, by path relative to `dir`, with its message
/// count and decoded digest, sorted by path.
pub fn log_digests(dir: &Path) -> Vec<(PathBuf, u64, u64)> {
    files_under(&dir.join("logs"))
        .iter()
        .map(|p| {
            let log = imsim::log::read_log(p).unwrap_or_else(|e| panic!("{e}"));
            (p.strip_prefix(dir).unwrap().to_path_buf(), log.messages, log.digest)
        })
        .collect()
}

/// What a finished run produced: its rows and every log's decoded digest.
pub fn results(dir: &Path) -> (String, Vec<(PathBuf, u64, u64)>) {
    (std::fs::read_to_string(dir.join("replications.csv")).unwrap(), log_digests(dir))
}

/// Rewrites the imsim log `good` into `bad` through the `mcap` crate's writer
/// (library name `library`): its schemas and channels, its metadata records
/// (before the channels when `metadata_first`, else after), then every message
/// with the (log, publish) times `stamp` gives it.
pub fn rewrite_log(
    good: &Path,
    bad: &Path,
    library: &str,
    metadata_first: bool,
    stamp: impl Fn(&mcap::Message) -> (u64, u64),
) {
    let bytes = std::fs::read(good).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(bad).unwrap());
    let mut w = mcap::WriteOptions::new().library(library).create(file).unwrap();
    let write_metadata = |w: &mut mcap::Writer<_>| {
        for index in &summary.metadata_indexes {
            w.write_metadata(&mcap::read::metadata(&bytes, index).unwrap()).unwrap();
        }
    };
    if metadata_first {
        write_metadata(&mut w);
    }
    let mut ids = std::collections::BTreeMap::new();
    for (id, c) in &summary.channels {
        let s = c.schema.as_ref().unwrap();
        let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
        ids.insert(*id, w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata).unwrap());
    }
    if !metadata_first {
        write_metadata(&mut w);
    }
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let (log_time, publish_time) = stamp(&m);
        let header = mcap::records::MessageHeader {
            channel_id: ids[&m.channel.id],
            sequence: m.sequence,
            log_time,
            publish_time,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    w.finish().unwrap();
}
