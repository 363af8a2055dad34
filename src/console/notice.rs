//! Lines for a person on stderr, imsim's one writer of them: warnings (the
//! job goes on), notes (what a second signal does now, an interruption's
//! closing line) and the binary's error line. Each is written as one line
//! of bounded length ([`one_line`]) after `imsim: `. A library caller (the
//! Python package, whose warnings go through Python's `warnings`) may
//! [`route`] them elsewhere for the length of a call.

use super::print::one_line;
use std::io::Write;
use std::sync::{Arc, Mutex};

/// What a line is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Something to know while the job goes on: `imsim: warning: …`.
    Warning,
    /// What the process does now, or what an interruption kept: `imsim: …`.
    Note,
    /// The command's error, its last line: `imsim: error: …`.
    Error,
}

impl Kind {
    /// What stderr shows after `imsim: `.
    fn prefix(self) -> &'static str {
        match self {
            Kind::Warning => "warning: ",
            Kind::Note => "",
            Kind::Error => "error: ",
        }
    }
}

/// Where lines go instead of stderr: it gets the kind and the line (already
/// one line, without `imsim: ` and the kind's prefix).
pub type Sink = Arc<dyn Fn(Kind, &str) + Send + Sync>;

/// The sink lines go to while one is routed; stderr otherwise.
static SINK: Mutex<Option<Sink>> = Mutex::new(None);

/// Sends every later line to `sink`, or back to stderr with `None`.
pub fn route(sink: Option<Sink>) {
    if let Ok(mut s) = SINK.lock() {
        *s = sink;
    }
}

/// Tells a warning: the job goes on.
pub fn warn(text: &str) {
    tell(Kind::Warning, text);
}

/// Tells a note: what the process does now, or what was kept.
pub fn note(text: &str) {
    tell(Kind::Note, text);
}

/// Tells the command's error line.
pub fn error(text: &str) {
    tell(Kind::Error, text);
}

/// Sends `text`, as one line, to the routed sink or to stderr (a stderr
/// that cannot be written is no reason to stop anything).
fn tell(kind: Kind, text: &str) {
    let line = one_line(text);
    let sink = SINK.lock().ok().and_then(|s| s.clone());
    match sink {
        Some(sink) => sink(kind, &line),
        None => {
            let _ = writeln!(std::io::stderr(), "imsim: {}{line}", kind.prefix());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_routed_line_reaches_the_sink_as_one_line() {
        // Only this test's lines: other unit tests (a live server's start)
        // may tell a note while the sink is routed.
        let got = Arc::new(Mutex::new(Vec::new()));
        let into = got.clone();
        route(Some(Arc::new(move |kind, line: &str| {
            if line.contains("[notice test]") {
                into.lock().unwrap().push((kind, line.to_string()));
            }
        })));
        warn("[notice test] two\nlines");
        note("[notice test] stopping");
        error("[notice test] bad");
        route(None);
        let got = got.lock().unwrap();
        assert_eq!(
            *got,
            [
                (Kind::Warning, "[notice test] two\\nlines".to_string()),
                (Kind::Note, "[notice test] stopping".to_string()),
                (Kind::Error, "[notice test] bad".to_string())
            ]
        );
    }
}
