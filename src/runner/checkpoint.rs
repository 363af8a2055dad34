//! Checkpoints: what an interrupted run needs to go on bit-identically.
//!
//! A run's checkpoint directory (`DIR/checkpoint/`) holds `manifest.json`
//! (the resolved job: what `imsim resume DIR` runs again) and one file per
//! group, `group-NNNNN.ckpt`, rewritten atomically (temp file, fsync,
//! rename) every `--checkpoint-every` trials and when the run is
//! interrupted. A group file is the format magic, the format version, the
//! hash of the job it belongs to (the manifest's, see [`job_hash`]), the
//! payload's length and checksum, then the payload: the state of every
//! replication of the group (every component, both random streams) and the
//! state of its record sink (e.g. how many messages each log holds, and
//! the messages of its open chunk). A manifest that was edited or replaced
//! no longer matches its group files and is refused.

use crate::error::{Error, Result};
use crate::outdir::layout::{alone_file, checkpoint_dir, group_index, is_group_file, manifest_file};
use crate::outdir::write_atomic;
use imsim_systems::digest::Digest;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The first bytes of every group file.
const MAGIC: &[u8; 8] = b"IMSIMCKP";

/// The layout of group files this build writes and reads (3: the job hash
/// in the header, the message counts of finished logs in the payload; 4:
/// each open log's messages since its last ended chunk, as the file shows
/// only ended chunks; 5: a replication's evaluation key in place of its
/// evaluation stream, issue 22, and a trial's per-trial sums of the
/// predictor readings, docs/model.md §4; 6: an experiment's groups no
/// longer keep their evaluations, which the figures read from the logs,
/// issue 34).
pub const FORMAT_VERSION: u32 = 6;

/// Bytes before the payload: magic, version, job hash, length, checksum.
const HEADER: usize = 8 + 4 + 8 + 8 + 8;

/// Trials per replication between two checkpoints when the user does not choose.
pub const DEFAULT_EVERY: u64 = 10_000;

/// How a run checkpoints its groups.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Checkpointing {
    /// The checkpoint directory (`DIR/checkpoint`).
    pub dir: PathBuf,
    /// Trials per replication (on average over its group) between two
    /// checkpoints of a group; 0: only when interrupted.
    pub every: u64,
    /// Start each group from its checkpoint file, if it has one (resume).
    pub resume: bool,
    /// Act as if SIGINT arrived once a group has made this many moves in
    /// this process (for tests of interruption at exact points).
    pub halt_after: Option<u64>,
    /// The [`job_hash`] of the job being run: written into every group
    /// file, and required of every group file read back.
    pub job: u64,
}

/// The replication that runs alone in its group (its position among the
/// run's inits), so that the group files always meet the layout they were
/// written in: a resume keeps the one `alone_file` names, or none if
/// group files exist without it (`wanted`, a paced replication, then
/// shares its group); otherwise `wanted`, recorded for a later resume.
pub fn alone(c: &Checkpointing, wanted: Option<usize>) -> Result<Option<usize>> {
    let file = alone_file(&c.dir);
    if c.resume {
        match std::fs::read_to_string(&file) {
            Ok(text) => {
                return text.trim().parse().map(Some).map_err(|_| {
                    Error::Input(format!(
                        "checkpoint {}: not a replication's position: restore it, or start over with --force",
                        file.display()
                    ))
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::unreadable("checkpoint", &file, e)),
        }
        let groups = std::fs::read_dir(&c.dir)
            .into_iter()
            .flatten()
            .flatten()
            .any(|e| e.file_name().to_str().is_some_and(is_group_file));
        if groups {
            if wanted.is_some() {
                crate::console::notice::warn(
                    "the shown replication shares its group with others (the run was checkpointed without --live-pace): they run at its pace",
                );
            }
            return Ok(None);
        }
    }
    if let Some(p) = wanted {
        std::fs::create_dir_all(&c.dir).map_err(|e| Error::io("create checkpoint directory", &c.dir, e))?;
        write_atomic(&file, format!("{p}\n").as_bytes())?;
    }
    Ok(wanted)
}

/// The hash binding a job to its checkpoints: of the job's JSON encoding
/// (the manifest's `job`, re-encoded, so its layout does not matter).
pub fn job_hash<T: Serialize>(job: &T) -> u64 {
    checksum(&serde_json::to_vec(job).unwrap_or_default())
}

fn checksum(payload: &[u8]) -> u64 {
    let mut d = Digest::default();
    d.bytes(payload);
    d.value()
}

/// Writes a group file of job `job` (its [`job_hash`]) atomically.
pub fn write_group(path: &Path, job: u64, payload: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("create checkpoint directory", dir, e))?;
    }
    let mut bytes = Vec::with_capacity(HEADER + payload.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&job.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&checksum(payload).to_le_bytes());
    bytes.extend_from_slice(payload);
    write_atomic(path, &bytes)
}

/// Reads a group file's payload; `None` if the group has no checkpoint yet.
/// A file that is not a checkpoint, of another format version, of another
/// job than `job` (its [`job_hash`]), truncated or damaged is an error naming it.
pub fn read_group(path: &Path, job: u64) -> Result<Option<Vec<u8>>> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::unreadable("checkpoint", path, e)),
    };
    let bad = |why: String| Error::Input(format!("checkpoint {}: {why}", path.display()));
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(bad("not an imsim checkpoint file".into()));
    }
    let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(bad(format!(
            "format version {version}, this imsim reads version {FORMAT_VERSION}; resume it with the imsim that wrote it"
        )));
    }
    let (len, sum) = (word(20), word(28));
    let payload = &bytes[HEADER..];
    if payload.len() as u64 != len {
        return Err(bad(format!("truncated ({} of {len} payload bytes)", payload.len())));
    }
    if checksum(payload) != sum {
        return Err(bad("damaged (checksum mismatch)".into()));
    }
    if word(12) != job {
        return Err(bad(format!(
            "belongs to another job than {} (the manifest was edited or replaced): restore the manifest, or start over with --force",
            manifest_file(path.parent().unwrap_or(Path::new("."))).display()
        )));
    }
    Ok(Some(payload.to_vec()))
}

/// Checks, before a resume, that `dir` holds no group file beyond the
/// job's `groups` groups (what a manifest edited to fewer replications or
/// larger groups would leave), naming the first such file.
pub fn check_groups(dir: &Path, groups: usize) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    let mut beyond: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            group_index(name).is_some_and(|i| i >= groups)
        })
        .collect();
    beyond.sort();
    match beyond.first() {
        None => Ok(()),
        Some(p) => Err(Error::Input(format!(
            "checkpoint {} belongs to another job than {}: the job has {groups} groups (the manifest was edited or replaced): restore the manifest, or start over with --force",
            p.display(),
            manifest_file(dir).display()
        ))),
    }
}

/// Checks, before a resume, every group file under the job's directory
/// `out` (its `checkpoint/` and each variant's `<variant>/checkpoint/`),
/// whether or not the job as the manifest now says would read it: each
/// must be a checkpoint of the job whose hash is `job`, so that a manifest
/// edited to another part of the work is refused rather than leaving the
/// interrupted work behind, orphaned.
pub fn check_job_files(out: &Path, job: u64) -> Result<()> {
    let mut dirs = vec![checkpoint_dir(out)];
    if let Ok(entries) = std::fs::read_dir(out) {
        let mut variants: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| checkpoint_dir(&e.path())))
            .filter(|d| d.is_dir())
            .collect();
        variants.sort();
        dirs.extend(variants);
    }
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(is_group_file))
            .collect();
        files.sort();
        for file in files {
            read_group(&file, job)?;
        }
    }
    Ok(())
}

/// Writes the manifest: the job `imsim resume` runs again, with the version
/// of imsim that started it.
pub fn write_manifest<T: Serialize>(dir: &Path, job: &T) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io("create checkpoint directory", dir, e))?;
    let manifest = serde_json::json!({
        "imsim_version": env!("CARGO_PKG_VERSION"),
        "format_version": FORMAT_VERSION,
        "job": job,
    });
    let text = serde_json::to_vec_pretty(&manifest)
        .map_err(|e| Error::Output(format!("cannot encode the checkpoint manifest: {e}")))?;
    write_atomic(&manifest_file(dir), &text)
}

/// Reads the manifest of `out`'s checkpoint directory: the job to resume.
pub fn read_manifest<T: DeserializeOwned>(out: &Path) -> Result<T> {
    let path = manifest_file(&checkpoint_dir(out));
    let text = std::fs::read_to_string(&path).map_err(|e| {
        let holds = crate::outdir::holds::holds(out).ok();
        let hint = if let Some((_, what)) = holds.as_ref().and_then(|h| h.results()) {
            format!("; it holds the finished results of {what}: there is nothing to resume")
        } else {
            "; only a run started with this imsim can be resumed".to_string()
        };
        Error::Input(format!(
            "no checkpoint to resume in {}: cannot read {}: {e}{hint}",
            out.display(),
            path.display()
        ))
    })?;
    let bad = |why: String| Error::Input(format!("checkpoint manifest {}: {why}", path.display()));
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    let version = value.get("imsim_version").and_then(|v| v.as_str()).unwrap_or("unknown");
    if version != env!("CARGO_PKG_VERSION") {
        return Err(bad(format!(
            "written by imsim {version}, this is imsim {}: resume it with the imsim that started it",
            env!("CARGO_PKG_VERSION")
        )));
    }
    let job = value.get("job").cloned().ok_or_else(|| bad("no `job`".into()))?;
    serde_json::from_value(job).map_err(|e| bad(format!("bad job: {e}")))
}

/// Removes a finished run's checkpoint directory (its results are written):
/// its manifest first, so that a stop meanwhile leaves a directory that
/// holds finished results, never an interrupted job with part of its
/// checkpoints (`crate::outdir::holds`).
pub fn remove(dir: &Path) -> Result<()> {
    crate::outdir::remove_file(&manifest_file(dir), "the finished run's checkpoint manifest")?;
    crate::outdir::remove_dir(dir, "the finished run's checkpoints")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outdir::layout::group_file;

    #[test]
    fn a_resume_keeps_the_layout_its_group_files_were_written_in() {
        let dir = std::env::temp_dir().join(format!("imsim-ckpt-alone-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let c = |resume| Checkpointing { dir: dir.clone(), every: 0, resume, halt_after: None, job: 1 };
        assert_eq!(alone(&c(false), None).unwrap(), None);
        assert!(!alone_file(&dir).exists(), "nothing to record");
        assert_eq!(alone(&c(false), Some(3)).unwrap(), Some(3), "a fresh run takes the paced replication");
        assert_eq!(alone(&c(true), None).unwrap(), Some(3), "and its resume keeps it alone");
        assert_eq!(alone(&c(true), Some(5)).unwrap(), Some(3), "whichever it shows");
        std::fs::remove_file(alone_file(&dir)).unwrap();
        assert_eq!(alone(&c(true), Some(5)).unwrap(), Some(5), "no group file yet: any layout");
        std::fs::remove_file(alone_file(&dir)).unwrap();
        write_group(&group_file(&dir, 0), 1, b"state").unwrap();
        assert_eq!(alone(&c(true), Some(5)).unwrap(), None, "group files of the plain layout");
        std::fs::write(alone_file(&dir), "five").unwrap();
        assert!(alone(&c(true), None).unwrap_err().to_string().contains("not a replication's position"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_group_file_reads_back_and_damage_is_an_error() {
        let dir = std::env::temp_dir().join(format!("imsim-ckpt-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = group_file(&dir, 3);
        assert_eq!(read_group(&path, 5).unwrap(), None, "no file yet");
        let payload: Vec<u8> = (0..1000u32).map(|i| (i * 7) as u8).collect();
        write_group(&path, 5, &payload).unwrap();
        assert_eq!(read_group(&path, 5).unwrap().as_deref(), Some(&payload[..]));
        assert!(read_group(&path, 6).unwrap_err().to_string().contains("belongs to another job"));
        assert_eq!(check_groups(&dir, 4).map_err(|e| e.to_string()), Ok(()));
        assert!(
            check_groups(&dir, 3)
                .unwrap_err()
                .to_string()
                .contains("group-00003.ckpt belongs to another job")
        );

        let good = std::fs::read(&path).unwrap();
        let mut flipped = good.clone();
        flipped[HEADER + 500] ^= 1;
        std::fs::write(&path, &flipped).unwrap();
        assert!(read_group(&path, 5).unwrap_err().to_string().contains("checksum"));
        std::fs::write(&path, &good[..good.len() - 10]).unwrap();
        assert!(read_group(&path, 5).unwrap_err().to_string().contains("truncated"));
        let mut other = good.clone();
        other[8] = 9;
        std::fs::write(&path, &other).unwrap();
        assert!(read_group(&path, 5).unwrap_err().to_string().contains("format version 9"));
        std::fs::write(&path, b"hello").unwrap();
        assert!(read_group(&path, 5).unwrap_err().to_string().contains("not an imsim checkpoint"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
