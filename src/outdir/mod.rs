//! The output directory of a job: one [`claim`] before a job writes into
//! it (its lock, then the refusal of an interrupted job or of finished
//! results of any command), the names of what a job leaves there
//! ([`layout`]), files written atomically and removed ([`files`]), and
//! names that become paths ([`paths`]).

pub mod files;
pub mod layout;
pub mod lock;
pub mod paths;

pub use files::{remove_dir, remove_file, write_atomic};

use crate::error::{Error, Result};
use crate::runner::checkpoint;
use lock::OutputLock;
use std::path::Path;

/// Claims `dir` for a job that will write into it: locks it for this
/// process's life (another process holding it is refused, naming its pid),
/// refuses a directory holding an interrupted job or the finished results
/// of any command unless `force`, and creates it. Hold the returned lock
/// until the job ends.
pub fn claim(dir: &Path, force: bool) -> Result<OutputLock> {
    let lock = OutputLock::acquire(dir)?;
    checkpoint::refuse_interrupted(dir, force)?;
    if let Some((file, what)) = layout::finished_by(dir)
        && !force
    {
        return Err(Error::Input(format!(
            "{} already holds the results of {what} ({file}); pass --force to replace them or choose another --out",
            dir.display()
        )));
    }
    create_dir(dir)?;
    Ok(lock)
}

/// Creates the directory `dir` (and its parents) where a job writes.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io("create output directory", dir, e))
}
