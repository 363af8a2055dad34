//! Standard output that never panics and never costs a result.
//!
//! Commands write their results to files first and print afterwards, through
//! [`out!`](crate::out) and [`outln!`](crate::outln). A closed stdout
//! (`imsim run | head -1`: `EPIPE`) is not an error, the Unix convention: the
//! rest of the output is dropped quietly, the command goes on and its files
//! are written. Any other write error (`> /dev/full`) also drops the rest and
//! is reported once by [`finish`] (exit code 1), after the command's work.
//! Messages for stderr go through [`one_line`], which keeps any value they
//! echo on one line and of bounded length.

use crate::error::{Error, Result};
use std::io::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once stdout cannot be written: later output is dropped.
static GONE: AtomicBool = AtomicBool::new(false);
/// The first write error other than a closed pipe, for [`finish`].
static FAILED: Mutex<Option<String>> = Mutex::new(None);

/// Writes `args` to stdout and flushes; see the module doc for errors.
pub fn write(args: std::fmt::Arguments) {
    if GONE.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        GONE.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe
            && let Ok(mut failed) = FAILED.lock()
        {
            failed.get_or_insert(e.to_string());
        }
    }
}

/// The error of a stdout that could not be written (other than a closed
/// pipe), once the command's work is done.
pub fn finish() -> Result<()> {
    match FAILED.lock().ok().and_then(|mut f| f.take()) {
        None => Ok(()),
        Some(e) => Err(Error::Output(format!(
            "cannot write to standard output: {e} (every file the command writes is written)"
        ))),
    }
}

/// Prints to stdout like `print!`, without panicking (see [`crate::console::print`]).
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::console::print::write(format_args!($($arg)*)) };
}

/// Prints a line to stdout like `println!`, without panicking (see [`crate::console::print`]).
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => { $crate::console::print::write(format_args!("{}\n", format_args!($($arg)*))) };
}

/// The longest run of non-space characters a message keeps whole.
const MAX_WORD: usize = 1024;
/// The longest message kept whole.
const MAX_MESSAGE: usize = 4096;

/// `message` as one line of bounded length, for stderr: control characters
/// (a newline in an echoed value) are escaped, a word longer than 1,024
/// characters (a 5 MB value) is cut with how much was cut, and so is a
/// message longer than 4,096 characters.
pub fn one_line(message: &str) -> String {
    let mut s = String::with_capacity(message.len().min(MAX_MESSAGE + 64));
    let mut word = 0usize;
    let mut chars = message.chars().peekable();
    while let Some(c) = chars.next() {
        if s.len() >= MAX_MESSAGE {
            let rest = c.len_utf8() + chars.map(char::len_utf8).sum::<usize>();
            s.push_str(&format!("… ({rest} more bytes)"));
            break;
        }
        word = if c.is_whitespace() { 0 } else { word + 1 };
        if word > MAX_WORD {
            let mut cut = c.len_utf8();
            while let Some(&n) = chars.peek()
                && !n.is_whitespace()
            {
                cut += n.len_utf8();
                chars.next();
            }
            s.push_str(&format!("… ({cut} more bytes)"));
            word = 0;
            continue;
        }
        match c {
            '\n' => s.push_str("\\n"),
            '\r' => s.push_str("\\r"),
            '\t' => s.push_str("\\t"),
            c if c.is_control() => s.push_str(&c.escape_unicode().to_string()),
            c => s.push(c),
        }
    }
    s
}

/// A user's value quoted for a message: in single quotes, control
/// characters escaped, cut after 64 characters with the length.
pub fn quoted(value: &str) -> String {
    const KEEP: usize = 64;
    let n = value.chars().count();
    let head: String = value.chars().take(KEEP).collect();
    let head = one_line(&head);
    if n > KEEP { format!("'{head}…' ({} bytes)", value.len()) } else { format!("'{head}'") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_escapes_control_characters_and_cuts_huge_words() {
        assert_eq!(one_line("plain message, kept as is"), "plain message, kept as is");
        assert_eq!(one_line("bad value 'a\nb'\r\t\u{7}"), "bad value 'a\\nb'\\r\\t\\u{7}");
        let huge = format!("got {} (hint)", "x".repeat(5_000_000));
        let line = one_line(&huge);
        assert!(line.len() < 1200, "{}", line.len());
        assert!(line.starts_with("got xxx") && line.ends_with("… (4998976 more bytes) (hint)"), "{line}");
        let spaced = "ab ".repeat(10_000);
        let line = one_line(&spaced);
        assert!(line.len() < MAX_MESSAGE + 40 && line.ends_with("more bytes)"), "{}", line.len());
    }

    #[test]
    fn quoted_values_are_short_and_on_one_line() {
        assert_eq!(quoted("tau"), "'tau'");
        assert_eq!(quoted("a\nb"), "'a\\nb'");
        let q = quoted(&"y".repeat(1000));
        assert_eq!(q, format!("'{}…' (1000 bytes)", "y".repeat(64)));
    }
}
