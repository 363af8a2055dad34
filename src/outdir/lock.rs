//! One process per output directory: [`OutputLock`] is an advisory lock on
//! `DIR/imsim.lock` (`flock`, through [`std::fs::File::try_lock`]), taken by
//! every command that writes into a directory (`run`, `experiment`,
//! `resume`, `merge`) before it reads or changes anything there, and held for the
//! process's life. The kernel releases it when the process ends, however it
//! ends (`kill -9` included), so a stale lock never blocks a resume. The file
//! holds the holder's pid, for the message the second process gets; it stays
//! in the directory (removing it would let two processes lock two files).

use super::layout::LOCK_FILE;
use crate::error::{Error, Result};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The exclusive lock on an output directory; released when dropped (or
/// when the process ends).
#[derive(Debug)]
pub struct OutputLock {
    /// Holding the open file holds the lock.
    _file: File,
    path: PathBuf,
}

impl OutputLock {
    /// Creates `dir` if needed and locks it. Another process holding it is
    /// bad input (exit code 2), one line naming its pid.
    pub fn acquire(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("create output directory", dir, e))?;
        let path = dir.join(LOCK_FILE);
        let fail = |e: std::io::Error| Error::io("lock", &path, e);
        let not_a_file = || {
            Error::Input(format!(
                "{} is not a regular file (a symlink, a directory, a pipe?): imsim's lock file must be one; remove it and try again",
                path.display()
            ))
        };
        if std::fs::symlink_metadata(&path).is_ok_and(|m| !m.is_file()) {
            return Err(not_a_file());
        }
        let mut options = OpenOptions::new();
        options.read(true).write(true).create(true).truncate(false);
        // Never through a symlink put there after the check above.
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NOFOLLOW);
        let mut file = options.open(&path).map_err(|e| {
            if std::fs::symlink_metadata(&path).is_ok_and(|m| !m.is_file()) { not_a_file() } else { fail(e) }
        })?;
        if !file.metadata().map_err(fail)?.is_file() {
            return Err(not_a_file());
        }
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut pid = String::new();
                let _ = file.read_to_string(&mut pid);
                let holder = match pid.trim().parse::<u32>() {
                    Ok(pid) => format!("pid {pid}"),
                    Err(_) => "a process that has not written its pid yet".to_string(),
                };
                return Err(Error::Input(format!(
                    "{} is in use by another imsim ({holder}); wait for it to end, or stop it and then `imsim resume {}`",
                    dir.display(),
                    dir.display()
                )));
            }
            Err(TryLockError::Error(e)) => return Err(fail(e)),
        }
        file.set_len(0).and_then(|()| file.rewind()).map_err(fail)?;
        writeln!(file, "{}", std::process::id()).and_then(|()| file.sync_data()).map_err(fail)?;
        Ok(Self { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_directory_is_refused_naming_the_holder_until_released() {
        let dir = std::env::temp_dir().join(format!("imsim-lock-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let lock = OutputLock::acquire(&dir).unwrap();
        assert_eq!(lock.path(), dir.join(LOCK_FILE));
        let held = std::fs::read_to_string(lock.path()).unwrap();
        assert_eq!(held.trim(), std::process::id().to_string());
        let e = OutputLock::acquire(&dir).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let e = e.to_string();
        assert!(e.contains(&format!("in use by another imsim (pid {})", std::process::id())), "{e}");
        drop(lock);
        let again = OutputLock::acquire(&dir).unwrap();
        drop(again);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_lock_file_that_is_a_symlink_is_refused_and_its_target_untouched() {
        let dir = std::env::temp_dir().join(format!("imsim-lock-link-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("precious.txt");
        std::fs::write(&target, "keep me\n").unwrap();
        std::os::unix::fs::symlink(&target, dir.join(LOCK_FILE)).unwrap();
        let e = OutputLock::acquire(&dir).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("is not a regular file"), "{e}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me\n");
        std::fs::remove_file(dir.join(LOCK_FILE)).unwrap();
        std::fs::create_dir(dir.join(LOCK_FILE)).unwrap();
        assert!(OutputLock::acquire(&dir).unwrap_err().to_string().contains("is not a regular file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
