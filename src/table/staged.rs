//! [`Staged`]: a table file written beside its path, then moved into place
//! whole, so a reader never sees half a table and a failed write leaves
//! the old one.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The temporary file a table is written to before it is renamed to `path`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// A file written through a buffer into [`tmp_path`], then synced and
/// renamed to its path, like [`write_atomic`](crate::outdir::write_atomic).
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
