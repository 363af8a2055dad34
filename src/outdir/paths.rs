//! Names that become path components, and output paths that must stay
//! inside their output directory.
//!
//! A variant's name is a directory under `--out`; η_p is part of log and
//! default output directory names. [`plain_name`] refuses a name that could
//! leave the directory (`.`, `..`, a separator) or be no name (empty),
//! [`child`] checks a joined path lexically, and [`number`] writes a float
//! in its shortest round-trip form so that no value gives an overlong name.

use crate::error::{Error, Result};
use std::path::{Component, Path, PathBuf};

/// Why `name` cannot be one path component inside an output directory, if
/// it cannot: empty, `.` or `..`, or holding a separator or NUL.
pub fn plain_name(name: &str) -> std::result::Result<(), String> {
    if name.is_empty() {
        return Err("a name, got an empty one".into());
    }
    if name == "." || name == ".." {
        return Err(format!("a plain name, not {name:?} (it names a directory inside the output directory)"));
    }
    if name.contains(['/', '\\', '\0']) {
        return Err(format!(
            "a plain name without '/', '\\' or NUL, got {}",
            crate::console::print::quoted(name)
        ));
    }
    Ok(())
}

/// `dir` joined with `name`, which must be one plain component (see
/// [`plain_name`]); the result is checked to lie inside `dir`.
pub fn child(dir: &Path, name: &str) -> Result<PathBuf> {
    plain_name(name)
        .map_err(|why| Error::Input(format!("{}: an output name must be {why}", dir.display())))?;
    let path = dir.join(name);
    inside(dir, &path)?;
    Ok(path)
}

/// Checks that `path` is `dir` or lies under it, lexically: after `dir`,
/// only plain components (no `..`, no root, no `.`).
pub fn inside(dir: &Path, path: &Path) -> Result<()> {
    let outside = || {
        Error::Input(format!(
            "{} is not inside the output directory {}: refusing to write there",
            path.display(),
            dir.display()
        ))
    };
    let rest = path.strip_prefix(dir).map_err(|_| outside())?;
    if rest.components().all(|c| matches!(c, Component::Normal(_))) { Ok(()) } else { Err(outside()) }
}

/// `x` for a file name: Rust's plain decimal form when it is short (so
/// `0.05` stays `0.05`), else the shorter exponent form (`1e308`, not 309
/// digits; `1e-320`, not 322). Both read back to the same bits.
pub fn number(x: f64) -> String {
    imsim_systems::params::short_number(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_names_are_path_components() {
        for ok in ["a", "rho-0.7", "...", ".hidden", "x..y"] {
            assert_eq!(plain_name(ok), Ok(()), "{ok}");
        }
        for bad in ["", ".", "..", "a/b", "/", "a\\b", "../x", "a\0"] {
            assert!(plain_name(bad).is_err(), "{bad:?}");
        }
        let out = Path::new("out/exp");
        assert_eq!(child(out, "a").unwrap(), out.join("a"));
        assert!(child(out, "..").unwrap_err().to_string().contains("not \"..\""));
        assert!(inside(out, &out.join("a/b.csv")).is_ok());
        assert!(inside(out, &out.join("../b.csv")).is_err());
        assert!(inside(out, Path::new("elsewhere/b")).is_err());
    }

    #[test]
    fn numbers_are_short_and_round_trip() {
        for (x, name) in
            [(0.05, "0.05"), (0.005, "0.005"), (0.0, "0"), (1.0, "1"), (1e308, "1e308"), (1e-320, "1e-320")]
        {
            assert_eq!(number(x), name);
            assert_eq!(number(x).parse::<f64>().unwrap().to_bits(), f64::to_bits(x));
        }
        assert_eq!(number(f64::MIN_POSITIVE / 3.0).parse::<f64>().unwrap(), f64::MIN_POSITIVE / 3.0);
    }
}
