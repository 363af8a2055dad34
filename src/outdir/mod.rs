//! The output directory of a job: one [`claim`] before a job writes into
//! it (its lock, then the refusal of an interrupted job or of finished
//! results of any command), what it holds ([`holds`]), the names of what a
//! job leaves there ([`layout`]), files written atomically and removed
//! ([`files`]), and names that become paths ([`paths`]).

pub mod files;
pub mod holds;
pub mod layout;
pub mod lock;
pub mod paths;
pub mod shard;

pub use files::{remove_dir, remove_file, write_atomic};

use crate::error::{Error, Result};
use holds::Holds;
use lock::OutputLock;
use std::path::{Path, PathBuf};

/// Claims `dir` for a job that will write into it: locks it for this
/// process's life (another process holding it is refused, naming its pid)
/// and creates it, then, unless `force`, refuses it if it holds an
/// interrupted job or the results of any command ([`Locked::claim`]).
/// Hold the returned lock until the job ends.
pub fn claim(dir: &Path, force: bool) -> Result<OutputLock> {
    if force { OutputLock::acquire(dir) } else { Locked::acquire(dir)?.claim() }
}

/// An output directory whose lock this process holds, and what it held
/// once locked: asked once, so that what a command decides from it stays
/// true while it holds the lock.
#[derive(Debug)]
pub struct Locked {
    dir: PathBuf,
    lock: OutputLock,
    holds: Holds,
}

impl Locked {
    /// Locks `dir` (creating it) for this process's life, another process
    /// holding it refused naming its pid, then reads what it holds.
    pub fn acquire(dir: &Path) -> Result<Self> {
        let lock = OutputLock::acquire(dir)?;
        Ok(Self { dir: dir.to_path_buf(), lock, holds: holds::holds(dir)? })
    }

    /// What the directory holds.
    pub fn holds(&self) -> &Holds {
        &self.holds
    }

    /// The lock, for a command that goes on with what the directory holds.
    pub fn into_lock(self) -> OutputLock {
        self.lock
    }

    /// The lock, for a job that will write into the directory: one holding
    /// an interrupted job (the user probably wants `imsim resume`) or the
    /// results of any command is refused (bad input, naming the way on).
    pub fn claim(self) -> Result<OutputLock> {
        let dir = self.dir.display();
        if let Holds::Interrupted { .. } = self.holds {
            return Err(Error::Input(format!(
                "{dir} holds an interrupted run; continue it with `imsim resume {dir}`, or pass --force to start over"
            )));
        }
        if let Some((file, what)) = self.holds.results() {
            return Err(Error::Input(format!(
                "{dir} already holds the results of {what} ({file}); pass --force to replace them or choose another --out"
            )));
        }
        Ok(self.lock)
    }
}

/// Empties `dir` of everything imsim writes there (results, summaries,
/// figures, logs, checkpoints, and whole variant directories of any earlier
/// job), for `--force`: afterwards it holds exactly what the new command
/// writes. What imsim never writes is left in place and named in one
/// warning line; the lock stays.
pub fn clear(dir: &Path) -> Result<()> {
    let mut left = Vec::new();
    let variants = layout::variant_dirs(dir);
    clear_into(dir, &mut left, &variants)?;
    if !left.is_empty() {
        let names: Vec<String> = left.iter().map(|p| p.display().to_string()).collect();
        crate::console::notice::warn(&format!(
            "--force left what imsim does not write in {}: {}",
            dir.display(),
            names.join(", ")
        ));
    }
    Ok(())
}

/// Removes what imsim writes from `dir` and, recursively, from its
/// sub-directories named in `variants`; collects the rest in `left`.
fn clear_into(dir: &Path, left: &mut Vec<PathBuf>, variants: &[String]) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if name == layout::LOCK_FILE {
            continue;
        }
        let is_dir = path.symlink_metadata().is_ok_and(|m| m.is_dir());
        if layout::is_written(name) {
            if is_dir { remove_dir(&path, "old results")? } else { remove_file(&path, "old results")? }
        } else if is_dir && variants.iter().any(|v| v == name) {
            clear_into(&path, left, &[])?;
            // Gone if it held nothing else.
            let _ = std::fs::remove_dir(&path);
        } else {
            left.push(path);
        }
    }
    Ok(())
}

/// A new, empty directory beside `dir` (same file system) in which a
/// command builds what it will [`install`] into `dir`.
pub fn staging(dir: &Path) -> Result<PathBuf> {
    let staged = layout::staging_dir(dir);
    remove_dir(&staged, "an old staging directory")?;
    create_dir(&staged)?;
    Ok(staged)
}

/// Moves everything `staged` holds into `dir`, after emptying `dir` of what
/// imsim writes ([`clear`]): the files marking results finished move last,
/// so `dir` is never marked finished before it is whole. Then `staged` goes.
pub fn install(staged: &Path, dir: &Path) -> Result<()> {
    clear(dir)?;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(staged)
        .map_err(|e| Error::io("read", staged, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    // A variant's directory moves whole; the files marking `dir` finished last.
    entries
        .sort_by_key(|p| (p.file_name().and_then(|n| n.to_str()).is_some_and(holds::is_marker), p.clone()));
    for from in entries {
        let to = dir.join(from.file_name().unwrap_or_default());
        std::fs::rename(&from, &to).map_err(|e| Error::io("move into place", &to, e))?;
    }
    remove_dir(staged, "the staging directory")
}

/// Creates the directory `dir` (and its parents) where a job writes.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io("create output directory", dir, e))
}
