//! The library's errors as the package's exceptions (`imsim.Error` and its
//! subclasses, defined in `imsim/__init__.py`), one per exit class of the
//! CLI, each with the CLI's one-line message and its exit code; and
//! [`guard`], which keeps a Rust panic from reaching Python as one.

use imsim::error::{Error, Result};
use pyo3::prelude::*;

/// The exception class of `e`: its exit class (a kept-work error is its
/// cause's).
fn class(e: &Error) -> &'static str {
    match e {
        Error::Config(_) | Error::Unreadable { .. } | Error::Input(_) => "InputError",
        Error::Io { .. } | Error::Output(_) => "OutputError",
        Error::Check(_) => "CheckError",
        Error::Interrupted { .. } => "Interrupted",
        Error::Kept { cause, .. } => class(cause),
    }
}

/// The exception for `e`: its class, the CLI's message (what `imsim`
/// prints after `imsim: error: `) and `exit_code`.
pub fn raise(py: Python<'_>, e: &Error) -> PyErr {
    new(py, class(e), &imsim::console::print::one_line(&e.to_string()), e.exit_code())
}

/// An exception of the package's class `name` with `message` and `exit_code`.
pub fn new(py: Python<'_>, name: &str, message: &str, exit_code: u8) -> PyErr {
    let made = (|| -> PyResult<PyErr> {
        let error = py.import("imsim")?.getattr(name)?.call1((message,))?;
        error.setattr("exit_code", exit_code)?;
        Ok(PyErr::from_value(error))
    })();
    made.unwrap_or_else(|e| e)
}

/// Runs `f`, turning a panic into an [`Error::Output`] that names it as a
/// bug, so that Python gets an `imsim.Error`, never a `PanicException`.
pub fn guard<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|panic| Err(bug(&*panic)))
}

/// The error of a panic's payload.
pub fn bug(payload: &(dyn std::any::Any + Send)) -> Error {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_string());
    Error::Output(format!("internal error (a bug in imsim, please report it): {what}"))
}
