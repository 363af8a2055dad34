//! The output directory of a job: refusing one that holds finished results
//! or an interrupted run, clearing it with `--force`, writing files
//! atomically, and removing what a finished job no longer needs.

use crate::checkpoint;
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Creates the output directory `dir`, refusing one that already holds
/// finished results (its `marker` file exists) unless `force`.
pub fn prepare(dir: &Path, marker: &str, force: bool) -> Result<()> {
    if dir.join(marker).exists() && !force {
        return Err(Error::Input(format!(
            "{} already holds results; pass --force to overwrite them or choose another --out",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::Output(format!("cannot create output directory {}: {e}", dir.display())))
}

/// A directory holding an interrupted job is refused without `--force`:
/// the user probably wants `imsim resume`.
pub fn refuse_interrupted(dir: &Path, force: bool) -> Result<()> {
    if !force && checkpoint::manifest_file(&checkpoint::dir_of(dir)).exists() {
        return Err(Error::Input(format!(
            "{} holds an interrupted run; continue it with `imsim resume {}`, or pass --force to start over",
            dir.display(),
            dir.display()
        )));
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced,
/// then renamed over it. Errors name the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let fail = |e: std::io::Error| Error::Output(format!("cannot write {}: {e}", path.display()));
    let tmp =
        path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("out")));
    let mut f = std::fs::File::create(&tmp).map_err(fail)?;
    f.write_all(bytes).map_err(fail)?;
    f.sync_all().map_err(fail)?;
    std::fs::rename(&tmp, path).map_err(fail)
}

/// Removes the directory `dir` and everything in it; one that does not
/// exist is fine. `what` names it in the error.
pub fn remove_dir(dir: &Path, what: &str) -> Result<()> {
    match std::fs::remove_dir_all(dir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Output(format!("cannot remove {what} {}: {e}", dir.display()))),
    }
}

/// Removes the file `path`; one that does not exist is fine. `what` names
/// it in the error.
pub fn remove_file(path: &Path, what: &str) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Output(format!("cannot remove {what} {}: {e}", path.display()))),
    }
}
