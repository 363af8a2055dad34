//! `imsim export DIR [--format parquet|csv] [--out FILE [--force]]`: the
//! evaluations table rebuilt from the logs of a finished job
//! (`crate::table`), the same bytes the job wrote as `evaluations.parquet`.
//!
//! The table goes to `DIR/evaluations.parquet` (or `.csv`), the export's
//! own file, or to `--out FILE` outside `DIR`: never onto a file of the
//! job, never over a special file (a device, a FIFO, a socket), and over
//! an existing regular file only with `--force`.

use crate::cli::ExportArgs;
use crate::error::{Error, Result};
use crate::outdir::layout::{EVALUATIONS_CSV, EVALUATIONS_PARQUET};
use crate::outdir::lock::OutputLock;
use crate::table::{self, Format, source};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Checks that `DIR` holds a finished job, writes its table and says where.
pub fn export(args: &ExportArgs) -> Result<()> {
    let dir = &args.dir;
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(Error::Input(format!(
                "{} is a file, not a directory: give the output directory of a finished run or experiment",
                dir.display()
            )));
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return super::must_exist(dir),
        Err(e) => return Err(Error::unreadable("", dir, e)),
    }
    let name = match args.format {
        Format::Parquet => EVALUATIONS_PARQUET,
        Format::Csv => EVALUATIONS_CSV,
    };
    let own = [dir.join(EVALUATIONS_PARQUET), dir.join(EVALUATIONS_CSV)];
    let path = match &args.out {
        None => dir.join(name),
        Some(out) => check_out(dir, out, &own, args.force)?,
    };
    // Writing into DIR: no other imsim may be changing it meanwhile.
    let inside = path.parent().and_then(|p| std::fs::canonicalize(p).ok()) == std::fs::canonicalize(dir).ok();
    let _lock = if inside { Some(OutputLock::acquire(dir)?) } else { None };
    source::check_finished(dir)?;
    let rows = table::write(dir, args.format, &path)?;
    crate::outln!("{rows} rows written to {}", path.display());
    Ok(())
}

/// Where `--out FILE` writes: FILE, once it is known to be one of the
/// export's own files `own` in `dir` (rewritten as without `--out`), or
/// else not a file of the job in `dir` (anything under `dir`, or the same
/// file by another name: a link), not a special file, and not an existing
/// regular file unless `force`. Each refusal is one line, and nothing is
/// touched.
fn check_out(dir: &Path, out: &Path, own: &[PathBuf], force: bool) -> Result<PathBuf> {
    let refuse = |why: String| Error::Input(format!("--out {}: {why}", out.display()));
    let dir_real = std::fs::canonicalize(dir).map_err(|e| Error::unreadable("", dir, e))?;
    // The file as it will be named once written: its directory resolved
    // (a link to DIR counts as DIR), its name as given.
    let name = out.file_name().ok_or_else(|| refuse("not a file name".into()))?;
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let parent_real = std::fs::canonicalize(parent)
        .map_err(|e| refuse(format!("its directory {} cannot be used ({e})", parent.display())))?;
    let target = parent_real.join(name);
    let own_real: Vec<PathBuf> = own
        .iter()
        .filter_map(|p| Some(std::fs::canonicalize(p.parent()?).ok()?.join(p.file_name()?)))
        .collect();
    let job_file = |why: &str| {
        refuse(format!(
            "{why} {}, whose files imsim wrote: write the table outside it, or leave --out out (it goes to {})",
            dir.display(),
            own[0].display()
        ))
    };
    if own_real.contains(&target) {
        return Ok(out.to_path_buf());
    }
    if target.starts_with(&dir_real) {
        return Err(job_file("is inside the job's directory"));
    }
    let meta = match std::fs::metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out.to_path_buf()),
        Err(e) => return Err(refuse(format!("cannot be examined ({e})"))),
    };
    if meta.is_dir() {
        return Err(refuse("is a directory: give a file name".into()));
    }
    if !meta.is_file() {
        return Err(refuse(
            "is not a regular file (a device, a FIFO or a socket): imsim writes the table to a regular file only, never over a special one"
                .into(),
        ));
    }
    // The same file under another name (a symbolic or hard link).
    let real = std::fs::canonicalize(out).unwrap_or(target.clone());
    if (real.starts_with(&dir_real) && !own_real.contains(&real)) || owned_inode(&dir_real, &meta, &own_real)
    {
        return Err(job_file("is a file of the job in"));
    }
    if !force {
        return Err(refuse("exists: add --force to replace it".into()));
    }
    Ok(out.to_path_buf())
}

/// Whether the file of `meta` is, by device and inode, one under `dir`
/// other than the export's own files `own`.
fn owned_inode(dir: &Path, meta: &std::fs::Metadata, own: &[PathBuf]) -> bool {
    let id = (meta.dev(), meta.ino());
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for entry in entries.flatten() {
            let path = entry.path();
            let Ok(m) = std::fs::symlink_metadata(&path) else { continue };
            if m.is_dir() {
                stack.push(path);
            } else if (m.dev(), m.ino()) == id && !own.contains(&path) {
                return true;
            }
        }
    }
    false
}
