//! `imsim export DIR [--format parquet|csv] [--out FILE]`: the evaluations
//! table rebuilt from the logs of a finished job (`crate::table`), the same
//! bytes the job wrote as `evaluations.parquet`.

use crate::cli::ExportArgs;
use crate::error::{Error, Result};
use crate::outdir::lock::OutputLock;
use crate::table::{self, Format, source};

/// Checks that `DIR` holds a finished job, writes its table and says where.
pub fn export(args: &ExportArgs) -> Result<()> {
    let dir = &args.dir;
    if !dir.is_dir() {
        return Err(Error::Input(format!("{}: no such directory", dir.display())));
    }
    let name = match args.format {
        Format::Parquet => table::EVALUATIONS,
        Format::Csv => "evaluations.csv",
    };
    let path = args.out.clone().unwrap_or_else(|| dir.join(name));
    // Writing into DIR: no other imsim may be changing it meanwhile.
    let _lock = if args.out.is_none() { Some(OutputLock::acquire(dir)?) } else { None };
    source::check_finished(dir)?;
    let rows = table::write(dir, args.format, &path)?;
    crate::outln!("{rows} rows written to {}", path.display());
    Ok(())
}
