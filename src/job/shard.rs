//! Shards of an experiment: its whole replication list, which part of it
//! `--shard K/N` runs, and the shard manifest (`shard.json`,
//! [`crate::outdir::shard`]) that `imsim merge` checks before it puts the
//! parts together.
//!
//! The whole list, in this order: the variants in file order (an
//! experiment without variants is one unnamed variant), within each the
//! cells in file order ([`Experiment::inits`]), within each cell the
//! replications by index. Part K of N is [`Shard::range`] of that list:
//! contiguous, the parts' sizes differing by at most one.

use crate::error::{Error, Result};
use crate::experiment::Experiment;
use crate::experiment::inits::ExperimentInits;
use crate::outdir::shard::{Shard, ShardManifest};
use imsim_systems::digest::Digest;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One variant's share of a range of the whole replication list.
#[derive(Clone, Debug, PartialEq)]
pub struct Share {
    /// The variant's name (`None` for an experiment without variants).
    pub variant: Option<String>,
    /// The experiment as the variant runs it (no variants).
    pub run: Experiment,
    /// The global index of the variant's first replication.
    pub offset: usize,
    /// The replications of the share, as indices into the variant's
    /// [`Experiment::inits`]; never empty.
    pub replications: Range<usize>,
}

impl Share {
    /// The directory the share writes into under the job's directory `out`
    /// (`out` itself, or the variant's sub-directory); a variant name that
    /// is not a plain name (one that would lead outside `out`) is an error.
    pub fn dir(&self, out: &Path) -> Result<PathBuf> {
        self.variant.as_ref().map_or_else(|| Ok(out.to_path_buf()), |v| crate::outdir::paths::child(out, v))
    }

    /// The inits of the share's replications, in order.
    pub fn inits(&self) -> ExperimentInits {
        self.run.inits().within(self.replications.clone())
    }

    /// The global indices of the share's replications.
    pub fn global(&self) -> Range<usize> {
        self.offset + self.replications.start..self.offset + self.replications.end
    }
}

/// How many replications the whole list of `experiment` holds.
pub fn total(experiment: &Experiment) -> usize {
    experiment.variant_runs().len() * experiment.total_replications()
}

/// The shares of the variants that have replications in `global` (a range
/// of the whole list), in list order.
pub fn shares(experiment: &Experiment, global: Range<usize>) -> Vec<Share> {
    let per = experiment.total_replications();
    experiment
        .variant_runs()
        .into_iter()
        .enumerate()
        .filter_map(|(v, (variant, run))| {
            let offset = v * per;
            let start = global.start.clamp(offset, offset + per) - offset;
            let end = global.end.clamp(offset, offset + per) - offset;
            (start < end).then_some(Share { variant, run, offset, replications: start..end })
        })
        .collect()
}

/// The global replication range of `shard` of `experiment`.
pub fn range(experiment: &Experiment, shard: Shard) -> Result<Range<usize>> {
    let total = u32::try_from(total(experiment)).map_err(|_| {
        Error::Input(format!("the experiment has more than {} replications to shard", u32::MAX))
    })?;
    let r = shard.range(total);
    Ok(r.start as usize..r.end as usize)
}

/// The experiment's identity across machines: a digest of its resolved
/// content (every cell, variant and parameter, the overrides applied), as
/// hex; never of the path it was read from (`exp.toml`, `./exp.toml` and
/// its absolute path are one experiment).
pub fn experiment_hash(experiment: &Experiment) -> Result<String> {
    let content = Experiment { source: String::new(), ..experiment.clone() };
    let json = serde_json::to_vec(&content)
        .map_err(|e| Error::Output(format!("cannot encode the experiment: {e}")))?;
    let mut d = Digest::default();
    d.bytes(&json);
    Ok(format!("{:016x}", d.value()))
}

/// The (unfinished) manifest of `shard` of `experiment`.
pub fn manifest(experiment: &Experiment, shard: Shard) -> Result<ShardManifest> {
    Ok(ShardManifest {
        imsim_version: env!("CARGO_PKG_VERSION").to_string(),
        experiment: experiment_hash(experiment)?,
        shard,
        replications: range(experiment, shard)?,
        total: total(experiment),
        finished: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::file::{Overriding, parse};

    /// 3 cells (2 + 1 η_p, 3 and 2 replications) under 2 variants: 16 replications.
    const FILE: &str = "replications = 3\ntrials = 10\npredictor_lrs = [0.01, 0.02]\n\
        [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"sap\"\npredictor_lrs = [0.1]\nreplications = 2\n\
        [[variants]]\nname = \"a\"\n[[variants]]\nname = \"b\"\n";

    fn experiment(text: &str) -> Experiment {
        parse(text, "t.toml", "t", &Overriding::default()).unwrap()
    }

    /// Every (variant, replication index) the parts of an N-way split hold,
    /// in part order.
    fn split(e: &Experiment, n: u32) -> Vec<Vec<(Option<String>, usize)>> {
        (1..=n)
            .map(|k| {
                let global = range(e, Shard { k, n }).unwrap();
                let held: Vec<_> = shares(e, global.clone())
                    .into_iter()
                    .flat_map(|s| s.replications.clone().map(move |i| (s.variant.clone(), i)))
                    .collect();
                assert_eq!(held.len(), global.len(), "{k}/{n}");
                held
            })
            .collect()
    }

    #[test]
    fn every_replication_is_in_exactly_one_part() {
        for text in [FILE, "replications = 5\ntrials = 10\n[[cells]]\ncondition = \"random\"\n"] {
            let e = experiment(text);
            let all: Vec<(Option<String>, usize)> = e
                .variant_runs()
                .into_iter()
                .flat_map(|(v, run)| (0..run.total_replications()).map(move |i| (v.clone(), i)))
                .collect();
            assert_eq!(all.len(), total(&e));
            for n in [1, 2, 3, 7, total(&e) as u32 + 3] {
                let parts = split(&e, n);
                // Concatenated in part order, the parts are the whole list, in order.
                assert_eq!(parts.concat(), all, "N = {n}");
                let sizes: Vec<usize> = parts.iter().map(Vec::len).collect();
                let (min, max) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(max - min <= 1, "N = {n}: sizes {sizes:?}");
            }
        }
    }

    #[test]
    fn the_list_runs_variants_then_cells_then_replications() {
        let e = experiment(FILE);
        assert_eq!(total(&e), 16);
        // 4/4 is the last four of variant b: tp η_p=0.02 #1 and #2, then sap's two.
        let s = shares(&e, range(&e, Shard { k: 4, n: 4 }).unwrap());
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].variant.as_deref(), s[0].offset, s[0].replications.clone()), (Some("b"), 8, 4..8));
        let held: Vec<(usize, u32)> = s[0].inits().iter().map(|(c, i)| (c, i.id)).collect();
        assert_eq!(held, [(1, 1), (1, 2), (2, 0), (2, 1)]);
        // 2/3 straddles the variants.
        let s = shares(&e, range(&e, Shard { k: 2, n: 3 }).unwrap());
        let got: Vec<_> = s.iter().map(|s| (s.variant.clone().unwrap(), s.global())).collect();
        assert_eq!(got, [("a".to_string(), 5..8), ("b".to_string(), 8..10)]);
    }

    #[test]
    fn the_hash_names_the_resolved_experiment() {
        let e = experiment(FILE);
        let h = experiment_hash(&e).unwrap();
        assert_eq!(h, experiment_hash(&experiment(FILE)).unwrap());
        assert_eq!(h.len(), 16);
        let other =
            parse(FILE, "t.toml", "t", &Overriding { trials: Some(11), ..Default::default() }).unwrap();
        assert_ne!(experiment_hash(&other).unwrap(), h);
        // Issue 23: the path it was read from, however spelled, is no part of it.
        for source in ["./t.toml", "/abs/t.toml", "t.toml"] {
            let moved = parse(FILE, source, "t", &Overriding::default()).unwrap();
            assert_eq!(experiment_hash(&moved).unwrap(), h, "{source}");
        }
    }
}
