//! Files of an output directory written so that a crash never leaves half
//! of one (temporary file, fsync, rename), and removed where a finished or
//! forced job no longer needs them.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced,
/// then renamed over it ([`Staged`]). Errors name the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut staged = Staged::create(path)?;
    staged.write_all(bytes).map_err(|e| Error::io("write", path, e))?;
    staged.commit()
}

/// The temporary file a file is written to before it is renamed to `path`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(super::layout::TMP_SUFFIX);
    path.with_file_name(name)
}

/// A file written through a buffer into [`tmp_path`], then synced and
/// renamed to its path ([`Staged::commit`]): a reader never sees half of
/// it, and a failed write leaves the old file. [`write_atomic`] is its
/// one-shot form; the tables stream through it.
pub struct Staged {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
}

impl Staged {
    /// Opens the temporary file of `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let tmp = tmp_path(path);
        let file = std::fs::File::create(&tmp).map_err(|e| Error::io("write", path, e))?;
        Ok(Self { path: path.to_path_buf(), file: std::io::BufWriter::with_capacity(1 << 20, file) })
    }

    /// Flushes and syncs it, then renames it to its path.
    pub fn commit(self) -> Result<()> {
        let fail = |e: std::io::Error| Error::io("write", &self.path, e);
        let file = self.file.into_inner().map_err(|e| fail(e.into_error()))?;
        file.sync_all().map_err(fail)?;
        std::fs::rename(tmp_path(&self.path), &self.path).map_err(fail)
    }
}

impl std::io::Write for Staged {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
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
