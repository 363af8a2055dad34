//! One file per subcommand.

use crate::error::{Error, Result};
use std::path::Path;

pub mod calibrate;
pub mod experiment;
pub mod export;
pub mod inspect;
pub mod merge;
pub mod plot;
pub mod resume;
pub mod run;

/// Refuses a path that does not exist, saying that it is missing (one
/// line), before a command looks at what it holds.
pub(crate) fn must_exist(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(Error::Input(format!("{}: missing (no such file or directory)", path.display())))
        }
        _ => Ok(()),
    }
}
