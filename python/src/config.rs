//! Configurations between Python and the library: the embedded default as
//! JSON (a dict in Python), a dict's JSON as the TOML text the library
//! reads, and the conditions' names.

use crate::errors;
use imsim::error::Error;
use imsim_systems::Condition;
use imsim_systems::params::DEFAULT_TOML;
use pyo3::prelude::*;

/// The embedded default configuration (`systems/default.toml`) as JSON.
#[pyfunction]
pub fn default_config(py: Python<'_>) -> PyResult<String> {
    let table =
        imsim::config::parse_table(DEFAULT_TOML, "default.toml").map_err(|e| errors::raise(py, &e))?;
    serde_json::to_string(&table).map_err(|e| errors::raise(py, &Error::Output(e.to_string())))
}

/// The TOML text of a table given as JSON (a Python dict of `what`, e.g.
/// "config"): what a file holding the same keys would say.
#[pyfunction]
pub fn toml_of_json(py: Python<'_>, json: &str, what: &str) -> PyResult<String> {
    let bad = |why: String| errors::raise(py, &Error::Input(format!("{what}: {why}")));
    let table: toml::Table = serde_json::from_str(json).map_err(|e| bad(e.to_string()))?;
    toml::to_string(&table).map_err(|e| bad(e.to_string()))
}

/// The conditions' names, as `--condition` takes them.
#[pyfunction]
pub fn conditions() -> Vec<&'static str> {
    Condition::ALL.iter().map(|c| c.name()).collect()
}
