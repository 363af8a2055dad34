//! Interruption: SIGINT and SIGTERM ask the run to stop at the next move
//! boundary, write a checkpoint of every group and close its logs. A
//! second signal (two at the same instant, or Ctrl-C pressed twice) does
//! not cut that short: it says so and the checkpoint is finished. A third
//! exits at once, saying that the checkpoint being written is lost and
//! that `imsim resume` goes on from the last complete one. SIGXFSZ is
//! caught so that a file-size limit (`ulimit -f`) turns into a write error
//! with a message instead of killing the process.

use signal_hook::consts::{SIGINT, SIGTERM, SIGXFSZ};
use signal_hook::iterator::Signals;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The signal that asked the run to stop (0: none).
static REQUESTED: AtomicUsize = AtomicUsize::new(0);
/// Set by SIGXFSZ (only so the signal does not kill the process).
static FILE_TOO_LARGE: AtomicBool = AtomicBool::new(false);
/// Whether this process's handlers are settled: installed, or left to the
/// embedding program ([`leave_to_caller`]).
static DONE: std::sync::Once = std::sync::Once::new();

/// Installs the handlers (once per process; later calls do nothing). A
/// handler that cannot be installed leaves that signal's default behaviour.
pub fn install() {
    DONE.call_once(|| {
        let Ok(mut signals) = Signals::new([SIGINT, SIGTERM]) else { return };
        let _ = signal_hook::flag::register(SIGXFSZ, &FILE_TOO_LARGE);
        // Counts the signals (two at once may come as one: both ask the
        // same) and says what the second and third do.
        let _ = std::thread::Builder::new().name("imsim-signals".into()).spawn(move || {
            let mut seen = 0;
            for signal in signals.forever() {
                // The first signal is the one the run stops for.
                let _ = REQUESTED.compare_exchange(0, signal as usize, Ordering::Relaxed, Ordering::Relaxed);
                seen += 1;
                let name = name(signal);
                let line = match seen {
                    1 => continue,
                    2 => format!(
                        "{name} again: finishing the checkpoint the first signal started (a third signal exits at once, without it)"
                    ),
                    _ => format!(
                        "{name} a third time: exiting at once; the checkpoint being written is lost, and `imsim resume` goes on from the last complete one"
                    ),
                };
                crate::console::notice::note(&line);
                if seen > 2 {
                    std::process::exit(i32::from(crate::error::exit_status(signal)));
                }
            }
        });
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
