//! Running a command as the binary runs it (`imsim::run` on the parsed
//! command line), on a thread of its own, while the calling thread waits
//! without the GIL and checks Python's signals every [`POLL`]. A
//! KeyboardInterrupt (Ctrl-C, Jupyter's "interrupt kernel") asks the job
//! to stop as SIGINT stops the CLI: every group checkpoints, and the call
//! raises `imsim.Interrupted` with the CLI's message.
//!
//! imsim installs no signal handler in a Python process
//! ([`interrupt::leave_to_caller`]): Python's own handlers stay, so one
//! Ctrl-C is one KeyboardInterrupt, and a second one is an ordinary one.

use crate::errors;
use clap::Parser;
use imsim::error::Error;
use imsim::runner::interrupt;
use pyo3::prelude::*;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

/// How often the waiting thread takes the GIL to check for signals.
const POLL: Duration = Duration::from_millis(50);

/// SIGINT's number, for the stop request.
const SIGINT: i32 = 2;

/// Runs `imsim ARGV...` and returns when it ends; raises the package's
/// exception for its error.
#[pyfunction]
pub fn main(py: Python<'_>, argv: Vec<String>) -> PyResult<()> {
    let args = std::iter::once("imsim".to_string()).chain(argv);
    let cli = imsim::cli::Cli::try_parse_from(args)
        .map_err(|e| errors::new(py, "InputError", &imsim::cli::one_line(&e), 2))?;
    interrupt::leave_to_caller();
    interrupt::clear();
    // What Python printed comes before what the job prints.
    for stream in ["stdout", "stderr"] {
        let _ = py.import("sys").and_then(|sys| sys.getattr(stream)?.call_method0("flush"));
    }
    let (tx, mut rx) = mpsc::channel();
    let worker = std::thread::Builder::new()
        .name("imsim".into())
        .spawn(move || {
            let _ = tx.send(errors::guard(|| imsim::run(cli)));
        })
        .map_err(|e| errors::raise(py, &Error::Output(format!("cannot start the job's thread: {e}"))))?;
    let mut pending: Option<PyErr> = None;
    let done = loop {
        // `Receiver` is not `Sync`: it goes into the GIL-free closure and back.
        let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match got {
            Ok(done) => break done,
            Err(RecvTimeoutError::Disconnected) => {
                break Err(Error::Output("internal error: the job's thread ended without a result".into()));
            }
            Err(RecvTimeoutError::Timeout) => {}
        }
        if pending.is_none()
            && let Err(e) = py.check_signals()
        {
            interrupt::request(SIGINT);
            pending = Some(e);
        }
    };
    let _ = worker.join();
    match (done, pending) {
        (Ok(()), None) => Ok(()),
        // The job ended before it saw the request: the signal's own exception.
        (Ok(()), Some(signal)) => Err(signal),
        (Err(e), _) => Err(errors::raise(py, &e)),
    }
}
