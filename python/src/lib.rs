//! `imsim._imsim`: the native part of the Python package `imsim`, a thin
//! layer over the `imsim` library crate. A job runs as the binary runs it,
//! `imsim::run` on a parsed command line (`command`); its errors become
//! the package's exceptions (`errors`); its tables reach Python as Arrow
//! streams (`tables`, `logs`); configurations cross as JSON (`config`).
//! The Python wrappers (`python/imsim/__init__.py`) only turn keyword
//! arguments into the command line.
#![deny(missing_docs)]

mod command;
mod config;
mod errors;
mod logs;
mod tables;

use pyo3::prelude::*;

/// The module `imsim._imsim`.
#[pymodule]
fn _imsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(command::main, m)?)?;
    m.add_function(wrap_pyfunction!(config::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(config::toml_of_json, m)?)?;
    m.add_function(wrap_pyfunction!(config::conditions, m)?)?;
    m.add_function(wrap_pyfunction!(tables::replications, m)?)?;
    m.add_function(wrap_pyfunction!(tables::cells, m)?)?;
    m.add_function(wrap_pyfunction!(tables::evaluations, m)?)?;
    m.add_function(wrap_pyfunction!(logs::read_log, m)?)?;
    Ok(())
}
