//! Interruption: SIGINT and SIGTERM ask the run to stop at the next move
//! boundary, write a checkpoint and close its logs (a second signal exits at
//! once). SIGXFSZ is caught so that a file-size limit (`ulimit -f`) turns
//! into a write error with a message instead of killing the process.

use signal_hook::consts::{SIGINT, SIGTERM, SIGXFSZ};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The signal that asked the run to stop (0: none).
static REQUESTED: AtomicUsize = AtomicUsize::new(0);
/// Set by the first signal; arms the immediate exit on the second.
static ARMED: AtomicBool = AtomicBool::new(false);
/// Set by SIGXFSZ (only so the signal does not kill the process).
static FILE_TOO_LARGE: AtomicBool = AtomicBool::new(false);
/// Whether this process's handlers are settled: installed, or left to the
/// embedding program ([`leave_to_caller`]).
static DONE: std::sync::Once = std::sync::Once::new();

/// Installs the handlers (once per process; later calls do nothing). A
/// handler that cannot be installed leaves that signal's default behaviour.
pub fn install() {
    DONE.call_once(|| {
        for (signal, status) in [(SIGINT, 130), (SIGTERM, 143)] {
            // Order matters: the exit checks the flag the first signal sets.
            let _ = signal_hook::flag::register_conditional_shutdown(signal, status, &ARMED);
            let _ = signal_hook::flag::register_usize(signal, &REQUESTED, signal as usize);
            let _ = signal_hook::flag::register(signal, &ARMED);
        }
        let _ = signal_hook::flag::register(SIGXFSZ, &FILE_TOO_LARGE);
    });
}

/// The signal that asked the run to stop, if one did.
pub fn requested() -> Option<i32> {
    match REQUESTED.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s as i32),
    }
}

/// The signal's name, for messages.
pub fn name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Leaves signals to the program that embeds imsim (the Python package):
/// [`install`] then installs nothing in this process, and the embedder
/// stops a run with [`request`] when its own handler sees a signal. Without
/// effect once the handlers are installed.
pub fn leave_to_caller() {
    DONE.call_once(|| {});
}

/// Asks the running job to stop as if `signal` had arrived: every group
/// checkpoints at its next move boundary and the job ends with
/// [`Error::Interrupted`](crate::error::Error::Interrupted). For an
/// embedder that handles signals itself ([`leave_to_caller`]).
pub fn request(signal: i32) {
    REQUESTED.store(signal as usize, Ordering::Relaxed);
}

/// Forgets a stop asked for earlier, so that the next job in this process
/// runs (the flag is sticky: a job that ends leaves it set).
pub fn clear() {
    REQUESTED.store(0, Ordering::Relaxed);
}

/// Acts as if `signal` had arrived (for tests of interruption at exact points).
pub fn simulate(signal: i32) {
    request(signal);
}
