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
//!
//! Progress: with a Python callback, the job's progress feed tells an
//! [`Observed`] (`progress::observe_with`), and the waiting thread hands the
//! latest status to the callback, with the GIL, at most every [`POLL`].
//!
//! Warnings: the library's lines for a person (`console::notice`) are
//! routed to a queue for the length of the call, and the waiting thread
//! hands them to Python with the GIL: a warning to `warnings.warn` as an
//! `imsim.ImsimWarning`, a note to the `imsim` logger (`logging`).

use crate::errors;
use clap::Parser;
use imsim::console::notice::{self, Kind};
use imsim::console::progress::{self, Observer, Status};
use imsim::error::Error;
use imsim::runner::interrupt;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the waiting thread takes the GIL to check for signals.
const POLL: Duration = Duration::from_millis(50);

/// SIGINT's number, for the stop request.
const SIGINT: i32 = 2;

/// The latest progress of the running job, for the waiting thread.
#[derive(Default)]
struct Latest {
    /// The job's label (its condition, "experiment", …).
    label: String,
    /// Its status, when told one.
    status: Option<Status>,
    /// Whether it was told the end.
    finished: bool,
    /// How many times it was told.
    told: u64,
}

/// The observer of a job whose progress goes to a Python callback.
struct Observed {
    label: String,
    latest: Arc<Mutex<Latest>>,
}

impl Observed {
    fn tell(&self, status: &Status, finished: bool) {
        if let Ok(mut latest) = self.latest.lock() {
            latest.label.clone_from(&self.label);
            latest.status = Some(*status);
            latest.finished |= finished;
            latest.told += 1;
        }
    }
}

impl Observer for Observed {
    fn update(&self, status: &Status) {
        self.tell(status, false);
    }

    fn finish(&self, status: &Status) {
        self.tell(status, true);
    }
}

/// The lines the job told, in order, for the waiting thread.
type Told = Mutex<Vec<(Kind, String)>>;

/// Hands the lines the job told since the last call to Python: a warning
/// to `warnings.warn` (`imsim._warn`: category `imsim.ImsimWarning`, and
/// the caller's line outside the package), a note or an error to
/// `logging.getLogger("imsim")`. An error here (`-W error` turns a
/// warning into one) is the call's, as a progress callback's is.
fn deliver_told(py: Python<'_>, told: &Told) -> PyResult<()> {
    let lines = match told.lock() {
        Ok(mut t) if !t.is_empty() => std::mem::take(&mut *t),
        _ => return Ok(()),
    };
    for (kind, line) in lines {
        match kind {
            Kind::Warning => {
                py.import("imsim")?.call_method1("_warn", (line,))?;
            }
            Kind::Note | Kind::Error => {
                let logger = py.import("logging")?.call_method1("getLogger", ("imsim",))?;
                let method = if kind == Kind::Note { "info" } else { "error" };
                logger.call_method1(method, (line,))?;
            }
        }
    }
    Ok(())
}

/// Calls `callback` with the job's latest progress when it is news.
fn deliver(
    py: Python<'_>,
    latest: &Mutex<Latest>,
    seen: &mut u64,
    callback: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let (label, status, finished) = match latest.lock() {
        Ok(l) if l.told != *seen => {
            *seen = l.told;
            match l.status {
                Some(s) => (l.label.clone(), s, l.finished),
                None => return Ok(()),
            }
        }
        _ => return Ok(()),
    };
    let d = PyDict::new(py);
    d.set_item("label", label)?;
    d.set_item("replications", status.replications)?;
    d.set_item("total_replications", status.total_replications)?;
    d.set_item("trials", status.trials)?;
    d.set_item("total_trials", status.total_trials)?;
    d.set_item("rate", status.rate)?;
    d.set_item("eta", status.eta.map(|e| e.as_secs_f64()))?;
    d.set_item("elapsed", status.elapsed.as_secs_f64())?;
    d.set_item("text", progress::describe(&status))?;
    d.set_item("finished", finished)?;
    callback.call1((d,)).map(|_| ())
}

/// Runs `imsim ARGV...` and returns when it ends; raises the package's
/// exception for its error. With `progress`, the job's progress goes to
/// that callable (a dict: `label`, `trials`, `total_trials`,
/// `replications`, `total_replications`, `rate`, `eta`, `elapsed`, `text`,
/// `finished`) instead of the command line's bar or lines.
#[pyfunction]
#[pyo3(signature = (argv, progress=None))]
pub fn main(py: Python<'_>, argv: Vec<String>, progress: Option<Bound<'_, PyAny>>) -> PyResult<()> {
    let args = std::iter::once("imsim".to_string()).chain(argv);
    let cli = imsim::cli::Cli::try_parse_from(args)
        .map_err(|e| errors::new(py, "InputError", &imsim::cli::one_line(&e), 2))?;
    interrupt::leave_to_caller();
    interrupt::clear();
    // What Python printed comes before what the job prints.
    for stream in ["stdout", "stderr"] {
        let _ = py.import("sys").and_then(|sys| sys.getattr(stream)?.call_method0("flush"));
    }
    let latest = Arc::new(Mutex::new(Latest::default()));
    if progress.is_some() {
        let slot = latest.clone();
        progress::observe_with(Some(Arc::new(move |label: &str| {
            Arc::new(Observed { label: label.to_string(), latest: slot.clone() }) as Arc<dyn Observer>
        })));
    }
    let told = Arc::new(Told::default());
    let into = told.clone();
    notice::route(Some(Arc::new(move |kind, line: &str| {
        if let Ok(mut t) = into.lock() {
            t.push((kind, line.to_string()));
        }
    })));
    let ran = wait(py, cli, progress.as_ref(), &latest, &told);
    progress::observe_with(None);
    notice::route(None);
    // What was told before an error is handed over too; the error wins.
    let handed = deliver_told(py, &told);
    ran.and(handed)
}

/// Runs the job on its own thread and waits for it (see the module docs).
fn wait(
    py: Python<'_>,
    cli: imsim::cli::Cli,
    progress: Option<&Bound<'_, PyAny>>,
    latest: &Mutex<Latest>,
    told: &Told,
) -> PyResult<()> {
    let (tx, mut rx) = mpsc::channel();
    let worker = std::thread::Builder::new()
        .name("imsim".into())
        .spawn(move || {
            let _ = tx.send(errors::guard(|| imsim::run(cli)));
        })
        .map_err(|e| errors::raise(py, &Error::Output(format!("cannot start the job's thread: {e}"))))?;
    let mut pending: Option<PyErr> = None;
    let mut seen = 0;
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
        let news = match (progress, &pending) {
            (Some(callback), None) => deliver(py, latest, &mut seen, callback),
            _ => Ok(()),
        };
        let news = news.and_then(|()| if pending.is_none() { deliver_told(py, told) } else { Ok(()) });
        if pending.is_none()
            && let Err(e) = news.and_then(|()| py.check_signals())
        {
            interrupt::request(SIGINT);
            pending = Some(e);
        }
    };
    let _ = worker.join();
    if let (Some(callback), None) = (progress, &pending) {
        deliver(py, latest, &mut seen, callback)?;
    }
    match (done, pending) {
        (Ok(()), None) => Ok(()),
        // The job ended before it saw the request: the signal's own exception.
        (Ok(()), Some(e)) => Err(e),
        // A callback that raised stopped the job: its exception.
        (Err(Error::Interrupted { .. }), Some(e)) if !e.is_instance_of::<PyKeyboardInterrupt>(py) => Err(e),
        (Err(e), _) => Err(errors::raise(py, &e)),
    }
}
