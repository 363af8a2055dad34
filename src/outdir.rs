//! The output directory of a job: refusing one that holds finished results
//! (an interrupted job is refused by [`crate::checkpoint::refuse_interrupted`]),
//! writing files atomically, and removing what a finished job no longer needs.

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
    std::fs::create_dir_all(dir).map_err(|e| Error::io("create output directory", dir, e))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced,
/// then renamed over it. Errors name the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let fail = |e: std::io::Error| Error::io("write", path, e);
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
        Err(e) => Err(Error::io(&format!("remove {what}"), dir, e)),
    }
}

/// Removes the file `path`; one that does not exist is fine. `what` names
/// it in the error.
pub fn remove_file(path: &Path, what: &str) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(&format!("remove {what}"), path, e)),
    }
}
