//! `imsim merge SHARD_DIR... --out DIR`: the shards of an experiment put
//! together into what one machine's `imsim experiment` writes (`crate::job::merge`).

use crate::cli::MergeArgs;
use crate::error::Result;
use crate::job::merge;

/// Checks the shards, writes the merged experiment and says how its logs were gathered.
pub fn merge(args: &MergeArgs) -> Result<()> {
    args.shards.iter().try_for_each(|s| super::must_exist(s))?;
    let (gathered, fault) = merge::merge(&args.shards, &args.out, args.force)?;
    crate::outln!(
        "merged {} shards into {} (logs: {} hard-linked, {} copied)",
        args.shards.len(),
        args.out.display(),
        gathered.linked,
        gathered.copied
    );
    fault.map_or(Ok(()), Err)
}
