//! A shard's part of the output directory: which part of a job's
//! replications it runs (`--shard K/N`, [`Shard`]) and its manifest
//! (`shard.json`, [`ShardManifest`]), which says whether it is finished and
//! what `imsim merge` checks. What a shard's replications are is
//! `crate::job::shard`'s.

use super::layout::SHARD_JSON;
use super::write_atomic;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;

/// Part `k` (1-based) of `n` of a job's replications (`--shard K/N`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which part, 1..=n.
    pub k: u32,
    /// How many parts.
    pub n: u32,
}

impl Shard {
    /// The replication indices of this part of `replications`: contiguous,
    /// the parts' sizes differing by at most one. For a shard that passed
    /// [`Shard::check`].
    pub fn range(self, replications: u32) -> Range<u32> {
        let at = |i: u32| (u64::from(i) * u64::from(replications) / u64::from(self.n)) as u32;
        at(self.k - 1)..at(self.k)
    }

    /// The one rule for a shard (the command line's, a manifest's): 1 <= K
    /// <= N, and N <= `replications` where given (a run's parts are never
    /// empty; an experiment's may be, so that a fixed-size job array can run
    /// any experiment); the error names `key`.
    pub fn check(self, key: &str, replications: Option<u64>) -> std::result::Result<(), String> {
        let parts = self.k >= 1 && self.k <= self.n;
        match replications {
            Some(r) if !parts || u64::from(self.n) > r => {
                Err(format!("{key} must be K/N with 1 <= K <= N <= replications ({r}), got {self}"))
            }
            None if !parts => Err(format!("{key} must be K/N with 1 <= K <= N, got {self}")),
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// Parses `K/N` with 1 <= K <= N.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("expected K/N with 1 <= K <= N (e.g. 2/4), got '{s}'");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) =
            (k.trim().parse::<u32>().map_err(|_| bad())?, n.trim().parse::<u32>().map_err(|_| bad())?);
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

/// What `shard.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardManifest {
    /// The imsim that ran the shard.
    pub imsim_version: String,
    /// The hash of the experiment (`crate::job::shard::experiment_hash`) the shard is part of.
    pub experiment: String,
    /// Which part.
    pub shard: Shard,
    /// The global indices of its replications in the whole list.
    pub replications: Range<usize>,
    /// Replications in the whole list.
    pub total: usize,
    /// Whether every replication of the shard is done (written last).
    pub finished: bool,
}

impl ShardManifest {
    /// Writes it as `dir/shard.json`, atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let json = serde_json::to_vec_pretty(self)
            .map_err(|e| Error::Output(format!("cannot encode the shard manifest: {e}")))?;
        write_atomic(&dir.join(SHARD_JSON), &json)
    }

    /// Reads `dir/shard.json`; `None` when there is none.
    pub fn read(dir: &Path) -> Result<Option<Self>> {
        let path = dir.join(SHARD_JSON);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::unreadable("", &path, e)),
        };
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| Error::Input(format!("{}: not a shard manifest of this imsim: {e}", path.display())))
    }
}
