//! What an output directory holds ([`holds`]): the one answer every command
//! asks before it writes into a directory, resumes, exports or merges one,
//! and skips a variant a resumed job finished before its interruption.
//!
//! - **Interrupted**: its checkpoint manifest (`checkpoint/manifest.json`)
//!   is there. A job writes it before anything else and removes it first
//!   once its results are written, so it is there exactly while a job has
//!   work left.
//! - **A shard**: `shard.json` is there; it says whether the shard is
//!   finished (written last).
//! - **Finished**: a file that a command writes last is there ([`FINISHED`],
//!   in the order they are looked for), and it is neither of the above.

use super::layout::{
    CELLS_CSV, REPLICATIONS_CSV, RESULTS_JSON, SHARD_JSON, VARIANTS_CSV, checkpoint_dir, manifest_file,
};
use super::shard::ShardManifest;
use crate::error::Result;
use std::path::{Path, PathBuf};

/// What an output directory (a job's, or a variant's inside one) holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Holds {
    /// Nothing that marks it: no directory, an empty one, or one without
    /// the files below.
    Nothing,
    /// An interrupted job: `manifest`, the job `imsim resume` runs again;
    /// `shard`, its `shard.json` when the job is a shard.
    Interrupted {
        /// The checkpoint manifest.
        manifest: PathBuf,
        /// The shard's manifest, when the job is a shard.
        shard: Option<ShardManifest>,
    },
    /// A shard's part of an experiment, not interrupted: its manifest says
    /// whether it is finished.
    Shard(ShardManifest),
    /// Finished results: the file marking them, and the command that wrote them.
    Finished {
        /// The file (one of [`FINISHED`]).
        file: &'static str,
        /// The command, as an error message names it (e.g. "`imsim run`").
        by: &'static str,
    },
}

/// The files whose presence marks finished results, each with the command
/// that writes it last, in the order they are looked for: a run's
/// summary; an experiment's over its variants; an experiment's (or a
/// variant's, or a merge's) cells; a shard's manifest; a shard's variant's
/// rows (what it writes last).
pub const FINISHED: [(&str, &str); 5] = [
    (RESULTS_JSON, "`imsim run`"),
    (VARIANTS_CSV, "`imsim experiment` (with variants)"),
    (CELLS_CSV, "`imsim experiment` or `imsim merge`"),
    (SHARD_JSON, "`imsim experiment --shard`"),
    (REPLICATIONS_CSV, "`imsim experiment --shard` (a variant's part)"),
];

/// What `dir` holds. A `shard.json` that is not a shard manifest of this
/// imsim is an error naming it.
pub fn holds(dir: &Path) -> Result<Holds> {
    let manifest = manifest_file(&checkpoint_dir(dir));
    let shard = if dir.join(SHARD_JSON).exists() { ShardManifest::read(dir)? } else { None };
    Ok(if manifest.exists() {
        Holds::Interrupted { manifest, shard }
    } else if let Some(shard) = shard {
        Holds::Shard(shard)
    } else {
        match FINISHED.into_iter().find(|(file, _)| dir.join(file).exists()) {
            Some((file, by)) => Holds::Finished { file, by },
            None => Holds::Nothing,
        }
    })
}

/// Whether a file of this name marks the results of its directory finished.
pub fn is_marker(name: &str) -> bool {
    FINISHED.iter().any(|(file, _)| *file == name)
}

impl Holds {
    /// Whether it holds a job's finished results: finished results, or a
    /// shard whose manifest says it is finished.
    pub fn is_finished(&self) -> bool {
        match self {
            Holds::Finished { .. } => true,
            Holds::Shard(shard) => shard.finished,
            Holds::Nothing | Holds::Interrupted { .. } => false,
        }
    }

    /// The file marking the results it holds and the command that wrote
    /// them, for finished results or a shard (finished or not); `None` for
    /// nothing or an interrupted job.
    pub fn results(&self) -> Option<(&'static str, &'static str)> {
        match self {
            Holds::Finished { file, by } => Some((file, by)),
            Holds::Shard(_) => FINISHED.into_iter().find(|(file, _)| *file == SHARD_JSON),
            Holds::Nothing | Holds::Interrupted { .. } => None,
        }
    }

    /// The shard's manifest, interrupted or not.
    pub fn shard(&self) -> Option<&ShardManifest> {
        match self {
            Holds::Shard(shard) | Holds::Interrupted { shard: Some(shard), .. } => Some(shard),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outdir::shard::Shard;

    /// Each state, from an empty directory on, in the order a shard's job
    /// goes through them, then each command's marker.
    #[test]
    fn a_directory_holds_nothing_an_interrupted_job_a_shard_or_finished_results() {
        let dir = std::env::temp_dir().join(format!("imsim-holds-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(holds(&dir).unwrap(), Holds::Nothing, "no directory");
        std::fs::create_dir_all(checkpoint_dir(&dir)).unwrap();
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        assert_eq!(holds(&dir).unwrap(), Holds::Nothing, "a checkpoint directory without its manifest");

        let manifest = manifest_file(&checkpoint_dir(&dir));
        std::fs::write(&manifest, "{}").unwrap();
        let shard = ShardManifest {
            imsim_version: "0".into(),
            experiment: "e".into(),
            shard: Shard { k: 1, n: 2 },
            replications: 0..3,
            total: 6,
            finished: false,
        };
        shard.write(&dir).unwrap();
        let interrupted = holds(&dir).unwrap();
        assert_eq!(
            interrupted,
            Holds::Interrupted { manifest: manifest.clone(), shard: Some(shard.clone()) }
        );
        assert_eq!((interrupted.is_finished(), interrupted.results()), (false, None));
        assert_eq!(interrupted.shard(), Some(&shard));
        std::fs::write(dir.join(REPLICATIONS_CSV), "").unwrap();
        let finished = ShardManifest { finished: true, ..shard.clone() };
        finished.write(&dir).unwrap();
        assert!(!holds(&dir).unwrap().is_finished(), "interrupted until its manifest goes");

        std::fs::remove_file(&manifest).unwrap();
        assert_eq!(holds(&dir).unwrap(), Holds::Shard(finished.clone()));
        assert!(holds(&dir).unwrap().is_finished());
        assert_eq!(holds(&dir).unwrap().results(), Some((SHARD_JSON, "`imsim experiment --shard`")));
        shard.write(&dir).unwrap();
        assert!(!holds(&dir).unwrap().is_finished(), "an unfinished shard");
        std::fs::write(dir.join(SHARD_JSON), "{").unwrap();
        assert!(holds(&dir).unwrap_err().to_string().contains("not a shard manifest"));
        std::fs::remove_file(dir.join(SHARD_JSON)).unwrap();

        // Each marker, with what it outranks.
        for (file, by) in FINISHED.into_iter().rev().filter(|(f, _)| *f != SHARD_JSON) {
            std::fs::write(dir.join(file), "").unwrap();
            let h = holds(&dir).unwrap();
            assert_eq!(h, Holds::Finished { file, by });
            assert!(h.is_finished() && h.shard().is_none() && is_marker(file));
        }
        assert!(!is_marker("notes.txt") && !is_marker(crate::outdir::layout::EXPERIMENT_JSON));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
